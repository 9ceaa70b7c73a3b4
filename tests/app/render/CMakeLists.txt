# End-to-end tests of `trajdiff render` (generates a tiny dataset with `trajdiff gen` first).
if(TARGET trajdiff AND TARGET td_renderers)
  add_test(NAME test_app_render COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_render_cli.sh $<TARGET_FILE:trajdiff>)
  set_tests_properties(test_app_render PROPERTIES LABELS "app;renderers" TIMEOUT 180)
endif()
