# Shared CMake helpers: warnings per target, test registration with ctest labels, Python lookup.

# Warnings are per target, never global.
function(td_target_defaults target)
  target_compile_features(${target} PUBLIC cxx_std_17)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  endif()
endfunction()

# td_add_test(NAME name SOURCES a.cpp ... LIBS lib ... LABELS engine ... [TIMEOUT s])
function(td_add_test)
  cmake_parse_arguments(T "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  td_target_defaults(${T_NAME})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${T_NAME} PRIVATE
    TD_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TD_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_test(NAME ${T_NAME} COMMAND ${T_NAME})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  set_tests_properties(${T_NAME} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT}
    ENVIRONMENT "OMP_NUM_THREADS=2")
endfunction()

# Finds a python interpreter that can `import torch` (Debian's lives in /usr/bin/python3).
function(td_find_torch_python out)
  foreach(cand /usr/bin/python3 python3)
    find_program(_py NAMES ${cand} NO_CACHE)
    if(_py)
      execute_process(COMMAND ${_py} -c "import torch, numpy" RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
      if(rc EQUAL 0)
        set(${out} ${_py} PARENT_SCOPE)
        message(STATUS "Python with torch: ${_py}")
        return()
      endif()
    endif()
    unset(_py)
  endforeach()
  message(WARNING "No python3 that can `import torch, numpy` was found: install python3-torch "
                  "(scripts/install-deps.sh). The PyTorch reference tests will fail.")
  set(${out} "" PARENT_SCOPE)
endfunction()
