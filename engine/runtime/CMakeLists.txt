# engine/runtime: checkpoints (ours and Python state_dicts) and the planner service.
add_library(td_engine_runtime STATIC checkpoint.cpp pickle_fix.cpp planner.cpp)
td_target_defaults(td_engine_runtime)
target_include_directories(td_engine_runtime PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(td_engine_runtime PUBLIC td_engine_train td_engine_diffusion td_engine_model)
