# engine/core: errors, SE2 geometry, RNG, logging, progress bars, atomic file writes.
add_library(td_engine_core STATIC
  allocator.cpp
  atomic_file.cpp
  blas_threads.cpp
  cpu_topology.cpp
  dir_lock.cpp
  log.cpp
  progress.cpp
)
td_target_defaults(td_engine_core)
target_include_directories(td_engine_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(td_engine_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads ${CMAKE_DL_LIBS})
add_library(td::engine_core ALIAS td_engine_core)
