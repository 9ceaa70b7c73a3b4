# Renderer benchmarks (Google Benchmark): run ./bench_sensor_renderer --benchmark_repetitions=5.
add_executable(bench_sensor_renderer bench_sensor_renderer.cpp)
td_target_defaults(bench_sensor_renderer)
target_link_libraries(bench_sensor_renderer PRIVATE td::renderers benchmark::benchmark)

# Figure export (views + ImGui + OSMesa) at 2048x1024: ./bench_figure --benchmark_repetitions=5.
add_executable(bench_figure bench_figure.cpp)
td_target_defaults(bench_figure)
target_link_libraries(bench_figure PRIVATE td::renderers td::studio benchmark::benchmark)
