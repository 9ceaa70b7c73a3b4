# Tests of scripts/: the NAVSIM importer end to end (fixture -> navsim_import.py -> our C++ readers).
# The importer needs python3 + numpy: TD_TORCH_PYTHON when found (it has numpy), else /usr/bin/python3.
if(TD_TORCH_PYTHON)
  set(TD_IMPORT_PYTHON ${TD_TORCH_PYTHON})
else()
  set(TD_IMPORT_PYTHON /usr/bin/python3)
  execute_process(COMMAND ${TD_IMPORT_PYTHON} -c "import numpy" RESULT_VARIABLE _np_rc OUTPUT_QUIET ERROR_QUIET)
  if(NOT _np_rc EQUAL 0)
    message(WARNING "${TD_IMPORT_PYTHON} cannot `import numpy` (install python3-numpy): test_navsim_import will fail")
  endif()
endif()
td_add_test(NAME test_navsim_import SOURCES test_navsim_import.cpp LIBS td::engine_data td::engine_eval opencv_imgcodecs
            opencv_imgproc LABELS engine TIMEOUT 120)
# The --maps tests run `trajdiff eval` and `trajdiff render` on the imported scenes.
add_dependencies(test_navsim_import trajdiff)
target_compile_definitions(test_navsim_import PRIVATE TD_IMPORT_PYTHON="${TD_IMPORT_PYTHON}"
                           TD_TRAJDIFF_BIN="$<TARGET_FILE:trajdiff>")
# scripts/pdm_csv_diff.py on hand-written CSVs (ours vs a NAVSIM run_pdm_score CSV).
add_test(NAME test_pdm_csv_diff COMMAND ${TD_IMPORT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_pdm_csv_diff.py)
set_tests_properties(test_pdm_csv_diff PROPERTIES LABELS engine TIMEOUT 30)
# scripts/paper_tables.py on hand-written eval JSONs (single-sample rows from K-sample evaluations).
add_test(NAME test_paper_tables COMMAND ${TD_IMPORT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_paper_tables.py)
set_tests_properties(test_paper_tables PROPERTIES LABELS engine TIMEOUT 30)
# scripts/recipe.sh's training stages with a stand-in binary: their flags, and an interrupted or failed
# training stops the recipe.
add_test(NAME test_recipe COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_recipe.sh)
set_tests_properties(test_recipe PROPERTIES LABELS engine TIMEOUT 30)
