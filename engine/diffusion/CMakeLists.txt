# engine/diffusion: noise schedules, DDPM/DDIM samplers, step traces, trajectory normalisation.
add_library(td_engine_diffusion STATIC scheduler.cpp sampler.cpp)
td_target_defaults(td_engine_diffusion)
target_include_directories(td_engine_diffusion PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(td_engine_diffusion PUBLIC td_engine_model)
