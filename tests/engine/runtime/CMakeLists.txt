td_add_test(NAME test_engine_runtime SOURCES test_checkpoint.cpp test_planner.cpp
            LIBS td_engine_runtime LABELS engine)
