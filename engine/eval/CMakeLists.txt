# engine/eval: NAVSIM v1.1 PDM score (simulator, metrics, PDM-Closed) and the Scene adapter. No LibTorch.
add_library(td_engine_eval STATIC
  comfort.cpp
  from_scene.cpp
  geometry.cpp
  pdm_closed.cpp
  pdm_scene.cpp
  pdm_score.cpp
  score_scene.cpp
  scorer.cpp
  simulator.cpp
  traffic_lights.cpp
  trajectory.cpp
)
td_target_defaults(td_engine_eval)
target_link_libraries(td_engine_eval PUBLIC td_engine_core td_engine_data Eigen3::Eigen)
add_library(td::engine_eval ALIAS td_engine_eval)
