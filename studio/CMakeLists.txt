# studio: the studio core, no GL. Session (the one owner of studio state, applying typed commands),
# the worker thread, and the scene / plan / scoring service shared with `trajdiff render`. Links the
# engine and td_render_views (view-model types and figure builders, drawn into ImDrawLists only).
add_library(td_studio STATIC
  scene_service.cpp
  session.cpp
  worker.cpp
)
td_target_defaults(td_studio)
target_include_directories(td_studio PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(td_studio PUBLIC td::engine td_render_views)
add_library(td::studio ALIAS td_studio)
