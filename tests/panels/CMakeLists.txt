# Panel tests: pure logic (step statistics, scene filter/sort, scripts, settings; test_panels.cpp) and the whole
# studio driven headless on OSMesa by scripted input, with golden screenshots (test_studio_headless.cpp).
if(TARGET td_panels AND TARGET td_app_lib)
  td_add_test(NAME test_panels SOURCES test_panels.cpp test_studio_headless.cpp LIBS td_app_lib td_panels
              LABELS gui TIMEOUT 240)
endif()
