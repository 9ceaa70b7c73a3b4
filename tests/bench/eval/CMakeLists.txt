# Benchmarks of engine/eval: PDM scoring throughput (trajectories per second, one core).
add_executable(bench_pdm bench_pdm.cpp)
td_target_defaults(bench_pdm)
target_link_libraries(bench_pdm PRIVATE td_engine_eval benchmark::benchmark)
