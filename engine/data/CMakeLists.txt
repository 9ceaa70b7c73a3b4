# engine/data: scene model, dataset format IO, training features (no LibTorch).
add_library(td_engine_data STATIC
  scene.cpp
  sensor_preset.cpp
  dataset.cpp
  features.cpp
  pcd.cpp
)
td_target_defaults(td_engine_data)
target_link_libraries(td_engine_data PUBLIC td_engine_core opencv_core opencv_imgproc opencv_imgcodecs)
add_library(td::engine_data ALIAS td_engine_data)
