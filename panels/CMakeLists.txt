# panels: one interactive ImGui panel per file (drawn from the const Session, pushing Intents) and
# the registry. Panels read app/session.hpp's inline accessors only, so td_panels needs no app code.
file(GLOB TD_PANEL_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(td_panels STATIC ${TD_PANEL_SRC})
td_target_defaults(td_panels)
target_include_directories(td_panels PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(td_panels PUBLIC td_renderers)
add_library(td::panels ALIAS td_panels)
