# PyTorch reference test: the Python mirror (trajdiff_ref.py) writes a state_dict and outputs, we load and compare.
if(NOT TARGET td_engine_runtime)
  message(STATUS "tests/reference: engine/runtime is not in this tree yet, reference test not built")
  return()
endif()
td_add_test(NAME test_reference_pytorch SOURCES test_reference.cpp
            LIBS td_engine_runtime LABELS engine TIMEOUT 60)
# Empty when no interpreter can `import torch`: the test then fails with an explanation, never skips.
target_compile_definitions(test_reference_pytorch PRIVATE TD_TORCH_PYTHON="${TD_TORCH_PYTHON}")
