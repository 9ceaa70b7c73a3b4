# End-to-end `trajdiff plan` on hostile arguments and outputs (generates a tiny dataset first).
if(TARGET trajdiff AND TARGET td_renderers)
  add_test(NAME test_app_plan COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_plan_cli.sh $<TARGET_FILE:trajdiff>)
  set_tests_properties(test_app_plan PROPERTIES LABELS "app" TIMEOUT 120)
endif()
