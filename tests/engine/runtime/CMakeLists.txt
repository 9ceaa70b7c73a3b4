td_add_test(NAME test_engine_runtime SOURCES test_checkpoint.cpp test_formats.cpp test_planner.cpp
            LIBS td_engine_runtime LABELS engine)
# Python (Debian's /usr/bin/python3 with torch and numpy) crafts hostile files and reads ours without our code.
if(TD_TORCH_PYTHON)
  target_compile_definitions(test_engine_runtime PRIVATE TD_PYTHON="${TD_TORCH_PYTHON}")
endif()
