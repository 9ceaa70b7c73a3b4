# engine/train: heatmap targets, losses (and later the trainer).
add_library(td_engine_train STATIC heatmap_target.cpp losses.cpp)
td_target_defaults(td_engine_train)
target_include_directories(td_engine_train PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(td_engine_train PUBLIC td_engine_diffusion td_engine_model)
