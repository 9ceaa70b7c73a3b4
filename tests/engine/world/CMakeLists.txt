td_add_test(NAME test_engine_world SOURCES test_world.cpp test_world_events.cpp test_sensors.cpp LIBS td::engine_world LABELS engine TIMEOUT 120)
