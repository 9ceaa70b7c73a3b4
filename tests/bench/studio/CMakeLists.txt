# Studio frame time (a plain executable printing JSON, not a ctest test): the real StudioApp at
# 1600x900 on the demo dataset + demo checkpoint, K=10, scrubbing the denoising step every frame.
#   ./bench_studio --backend osmesa              (off screen)
#   xvfb-run -s "-screen 0 1600x900x24" ./bench_studio --backend glfw
if(TARGET td_app_lib AND TARGET td_panels)
  add_executable(bench_studio bench_studio.cpp)
  td_target_defaults(bench_studio)
  target_link_libraries(bench_studio PRIVATE td_app_lib td_panels)
  target_compile_definitions(bench_studio PRIVATE TD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
