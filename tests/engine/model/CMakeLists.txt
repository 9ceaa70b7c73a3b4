td_add_test(NAME test_engine_model SOURCES test_modules.cpp test_config.cpp test_fast_ops.cpp test_fast_kernels.cpp
            LIBS td_engine_runtime LABELS engine)
# The fast paths again on the other backends a build meets: the BLAS split (an official LibTorch build,
# with no visible oneDNN), oneDNN without the packed GEMM (a CPU without AVX2), and the packed GEMM's
# AVX2 kernel (this machine picks the AVX-512 one).
foreach(variant "blas_split;TD_LINEAR=split" "onednn;TD_LINEAR=dnnl" "avx2;TD_GEMM_ISA=avx2")
  list(GET variant 0 name)
  list(GET variant 1 env)
  add_test(NAME test_engine_fast_ops_${name} COMMAND test_engine_model --gtest_filter=FastOps.*:FastKernels.*)
  set_tests_properties(test_engine_fast_ops_${name} PROPERTIES LABELS engine TIMEOUT 120
    ENVIRONMENT "OMP_NUM_THREADS=2;${env}")
endforeach()
