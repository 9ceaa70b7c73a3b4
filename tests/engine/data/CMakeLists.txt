td_add_test(NAME test_engine_data SOURCES test_data.cpp LIBS td::engine_data LABELS engine TIMEOUT 60)
