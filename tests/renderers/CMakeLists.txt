# Renderer tests: all off screen through OSMesa, no display needed.
td_add_test(NAME test_renderers_gl SOURCES test_gl_context.cpp
            LIBS td::renderers LABELS renderers TIMEOUT 120)

# The GLFW window test needs an X server: it runs under xvfb-run when that exists (labels gui).
find_program(TD_XVFB_RUN xvfb-run)
if(TD_XVFB_RUN)
  add_executable(test_renderers_glfw test_glfw_context.cpp)
  td_target_defaults(test_renderers_glfw)
  target_link_libraries(test_renderers_glfw PRIVATE td::renderers GTest::gtest GTest::gtest_main)
  add_test(NAME test_renderers_glfw
           COMMAND ${TD_XVFB_RUN} -a -s "-screen 0 640x480x24" $<TARGET_FILE:test_renderers_glfw>)
  set_tests_properties(test_renderers_glfw PROPERTIES LABELS "renderers;gui" TIMEOUT 120)
endif()

td_add_test(NAME test_renderers_sensor SOURCES test_sensor_renderer.cpp
            LIBS td::renderers ${OpenCV_LIBS} LABELS renderers TIMEOUT 120)

td_add_test(NAME test_renderers_ground_mesh SOURCES test_ground_mesh.cpp
            LIBS td::renderers LABELS renderers TIMEOUT 60)

td_add_test(NAME test_renderers_golden SOURCES test_sensor_golden.cpp
            LIBS td::renderers td::engine_world LABELS renderers TIMEOUT 60)

td_add_test(NAME test_renderers_draw_passes SOURCES test_draw_passes.cpp
            LIBS td::renderers LABELS renderers TIMEOUT 60)

td_add_test(NAME test_renderers_color SOURCES test_color.cpp
            LIBS td::renderers LABELS renderers TIMEOUT 60)

# Subfolders with their own tests (views: goldens and geometry of the renderer views).
td_add_test_dirs(${CMAKE_CURRENT_SOURCE_DIR})
