# Python PyTorch benchmark of the mirror model: `ninja bench_reference_py` prints its JSON (not part of ctest).
if(TD_TORCH_PYTHON)
  add_custom_target(bench_reference_py
    COMMAND ${CMAKE_COMMAND} -E env OMP_NUM_THREADS=2
            ${TD_TORCH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/bench_reference.py --threads 2
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    USES_TERMINAL
    COMMENT "PyTorch reference benchmark (small, paper; 2 threads)")
endif()
