# Training throughput benchmark (samples/s of `trajdiff train`'s loop at the small preset).
add_executable(bench_train bench_train.cpp)
td_target_defaults(bench_train)
target_link_libraries(bench_train PRIVATE td_engine_train td_engine_world benchmark::benchmark)
target_compile_definitions(bench_train PRIVATE TD_BINARY_DIR="${PROJECT_BINARY_DIR}")
