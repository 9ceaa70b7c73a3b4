# End-to-end test of `trajdiff gen` on a tiny dataset (needs the OSMesa camera renderer).
if(TARGET trajdiff AND TARGET td_renderers)
  add_test(NAME test_app_gen COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_gen_cli.sh $<TARGET_FILE:trajdiff>)
  set_tests_properties(test_app_gen PROPERTIES LABELS "app" TIMEOUT 300)
endif()
