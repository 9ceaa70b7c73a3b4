td_add_test(NAME test_engine_data SOURCES test_data.cpp LIBS td::engine_data LABELS engine TIMEOUT 60)
td_add_test(NAME test_engine_data_pcd SOURCES test_pcd.cpp LIBS td::engine_data LABELS engine TIMEOUT 30)
