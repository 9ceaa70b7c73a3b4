# panels: one interactive ImGui panel per file (drawn from the const studio Session, pushing typed
# commands), the panel base that owns each window, the canvas helpers and the registry. Depends on
# the studio core and the renderers, never on app/.
file(GLOB TD_PANEL_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(td_panels STATIC ${TD_PANEL_SRC})
td_target_defaults(td_panels)
target_include_directories(td_panels PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(td_panels PUBLIC td_studio td_renderers)
add_library(td::panels ALIAS td_panels)
