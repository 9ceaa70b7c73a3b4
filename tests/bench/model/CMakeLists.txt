# Model benchmarks: encoder forward, one DiT step, full 20-step plans at K=1 and K=10 (small, paper),
# and the machine's single-precision matrix-multiply peak for the GFLOP/s comparison.
add_executable(bench_model bench_model.cpp)
td_target_defaults(bench_model)
target_link_libraries(bench_model PRIVATE td_engine_diffusion benchmark::benchmark)
# BM_FmaPeak runs at::parallel_for, which is inline: it needs LibTorch's OpenMP to use every thread.
find_package(OpenMP REQUIRED COMPONENTS CXX)
target_link_libraries(bench_model PRIVATE OpenMP::OpenMP_CXX)
