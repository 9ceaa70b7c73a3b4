td_add_test(NAME test_engine_model SOURCES test_modules.cpp test_config.cpp test_fast_ops.cpp
            LIBS td_engine_runtime LABELS engine)
# The fast paths again with the BLAS split forced: the path an official LibTorch build (no visible
# oneDNN) takes, which the default run on Debian's LibTorch never reaches.
add_test(NAME test_engine_fast_ops_blas_split COMMAND test_engine_model --gtest_filter=FastOps.*)
set_tests_properties(test_engine_fast_ops_blas_split PROPERTIES LABELS engine TIMEOUT 120
  ENVIRONMENT "OMP_NUM_THREADS=2;TD_LINEAR=split")
