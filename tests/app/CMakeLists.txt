# CLI end-to-end tests, one folder per subcommand.
td_add_test_dirs(${CMAKE_CURRENT_SOURCE_DIR})
