# End-to-end `trajdiff studio`: the real binary in a real window under xvfb-run, driven by X key
# presses (xdotool); bad input while running; a screenshot against a golden image.
if(TARGET trajdiff AND TARGET td_panels)
  add_test(NAME test_app_studio COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_studio_e2e.sh
           $<TARGET_FILE:trajdiff> ${CMAKE_CURRENT_SOURCE_DIR}/golden)
  set_tests_properties(test_app_studio PROPERTIES LABELS "app;gui" TIMEOUT 240)
endif()
