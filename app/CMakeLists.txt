# The trajdiff binary: main.cpp dispatches to one app/cmd_*.cpp per subcommand.
file(GLOB TD_APP_CMDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
file(GLOB TD_APP_EXTRA CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lib_*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/settings.cpp ${CMAKE_CURRENT_SOURCE_DIR}/studio_*.cpp)
add_library(td_app_lib STATIC args.cpp ${TD_APP_CMDS} ${TD_APP_EXTRA})
td_target_defaults(td_app_lib)
target_include_directories(td_app_lib PUBLIC ${PROJECT_SOURCE_DIR})
# app/ wires the parts: panels (which bring the studio core and the renderers) and the engine.
target_link_libraries(td_app_lib PUBLIC td::engine)
foreach(lib td_panels td_studio td_renderers)
  if(TARGET ${lib})
    target_link_libraries(td_app_lib PUBLIC ${lib})
  endif()
endforeach()
target_compile_definitions(td_app_lib PRIVATE TD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(trajdiff main.cpp)
td_target_defaults(trajdiff)
target_link_libraries(trajdiff PRIVATE td_app_lib)
