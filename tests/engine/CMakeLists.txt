# Engine tests, one folder per engine part.
td_add_test_dirs(${CMAKE_CURRENT_SOURCE_DIR})
