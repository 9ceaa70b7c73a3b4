# End-to-end tests of `trajdiff train` (datasets come from `trajdiff gen`, which needs the renderers):
# the CLI (files, resume, Ctrl-C, flags, bad usage) and data-parallel training (c10d Gloo, 2 ranks).
if(TARGET trajdiff AND TARGET td_renderers)
  set(td_train_python ${TD_TORCH_PYTHON})
  if(NOT td_train_python)
    set(td_train_python /usr/bin/python3)
  endif()
  add_test(NAME test_app_train COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_train_cli.sh $<TARGET_FILE:trajdiff>
           ${td_train_python})
  set_tests_properties(test_app_train PROPERTIES LABELS "app" TIMEOUT 300 ENVIRONMENT "OMP_NUM_THREADS=1")
  if(TD_TORCH_PYTHON)
    add_test(NAME test_app_train_durability
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_train_durability.sh $<TARGET_FILE:trajdiff> ${TD_TORCH_PYTHON})
    set_tests_properties(test_app_train_durability PROPERTIES LABELS "app" TIMEOUT 300 ENVIRONMENT "OMP_NUM_THREADS=1")
  endif()
  td_add_test(NAME test_app_train_ddp SOURCES test_train_ddp.cpp LIBS td::engine LABELS app TIMEOUT 300)
  add_dependencies(test_app_train_ddp trajdiff)
  target_compile_definitions(test_app_train_ddp PRIVATE TD_TRAJDIFF_BIN="$<TARGET_FILE:trajdiff>")
endif()
