# engine/train: heatmap targets, losses, data scaling, the feature cache + loader, and the trainer.
add_library(td_engine_train STATIC heatmap_target.cpp losses.cpp augment.cpp data_loader.cpp trainer.cpp)
td_target_defaults(td_engine_train)
target_include_directories(td_engine_train PUBLIC ${PROJECT_SOURCE_DIR})
# td_engine_runtime (checkpoints) links td_engine_train too: a cycle CMake allows between static libraries.
target_link_libraries(td_engine_train PUBLIC td_engine_diffusion td_engine_model td_engine_data td_engine_runtime
                      Threads::Threads)
