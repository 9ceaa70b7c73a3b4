# engine/train: heatmap targets, losses, data scaling, the feature cache + loader, the trainer and
# data-parallel training (c10d Gloo).
add_library(td_engine_train STATIC heatmap_target.cpp losses.cpp augment.cpp data_loader.cpp trainer.cpp
            distributed.cpp pretrained_init.cpp)
td_target_defaults(td_engine_train)
target_include_directories(td_engine_train PUBLIC ${PROJECT_SOURCE_DIR})
# td_engine_runtime (checkpoints) links td_engine_train too: a cycle CMake allows between static libraries.
target_link_libraries(td_engine_train PUBLIC td_engine_diffusion td_engine_model td_engine_data td_engine_runtime
                      Threads::Threads)
# c10d's Gloo process group is compiled into libtorch_cpu; its header needs Gloo's headers
# (Debian: libgloo-dev; official LibTorch archives ship them under include/).
find_path(TD_GLOO_INCLUDE gloo/algorithm.h HINTS ${TORCH_INCLUDE_DIRS})
if(TD_GLOO_INCLUDE)
  target_compile_definitions(td_engine_train PRIVATE TD_WITH_GLOO USE_C10D_GLOO)
  target_include_directories(td_engine_train PRIVATE ${TD_GLOO_INCLUDE})
  message(STATUS "Distributed training: c10d Gloo (headers in ${TD_GLOO_INCLUDE})")
else()
  message(WARNING "Gloo headers not found: trajdiff train --nproc / WORLD_SIZE will be unavailable")
endif()
