# engine/world: synthetic road world, agents, expert driver, LiDAR, log generation (no LibTorch, no GL).
add_library(td_engine_world STATIC
  geometry.cpp
  road_network.cpp
  scenario_setup.cpp
  traffic_model.cpp
  expert.cpp
  simulator.cpp
  sensors.cpp
  log_generator.cpp
)
td_target_defaults(td_engine_world)
target_link_libraries(td_engine_world PUBLIC td_engine_data td_engine_core opencv_core opencv_imgproc opencv_imgcodecs)
add_library(td::engine_world ALIAS td_engine_world)
