td_add_test(NAME test_engine_model SOURCES test_modules.cpp test_config.cpp test_fast_ops.cpp
            LIBS td_engine_runtime LABELS engine)
