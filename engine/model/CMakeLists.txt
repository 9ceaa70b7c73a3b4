# engine/model: the TrajDiff network (LibTorch C++ frontend) and its configuration.
add_library(td_engine_model STATIC
  config.cpp
  fast_ops.cpp
  fast_kernels.cpp
  fast_backbone.cpp
  attention.cpp
  backbone.cpp
  batch_norm.cpp
  trajbev.cpp
  tb_dit.cpp
  trajdiff.cpp
)
td_target_defaults(td_engine_model)
target_include_directories(td_engine_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(td_engine_model PUBLIC td_engine_core ${TORCH_LIBRARIES})
# at::parallel_for is inline in ATen's headers: fast_ops.cpp must be compiled with the OpenMP that
# LibTorch uses, or its loop silently runs on one thread.
find_package(OpenMP REQUIRED COMPONENTS CXX)
target_link_libraries(td_engine_model PRIVATE OpenMP::OpenMP_CXX)
target_compile_definitions(td_engine_model PRIVATE TD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
