# Google Benchmark targets; each subfolder with a CMakeLists.txt adds its own (bench_* executables).
if(TD_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  td_add_test_dirs(${CMAKE_CURRENT_SOURCE_DIR})
endif()
