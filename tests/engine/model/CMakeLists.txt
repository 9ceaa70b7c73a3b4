td_add_test(NAME test_engine_model SOURCES test_modules.cpp test_config.cpp test_fast_ops.cpp test_fast_kernels.cpp
            LIBS td_engine_runtime LABELS engine)
td_add_test(NAME test_engine_model_config SOURCES test_config_validate.cpp LIBS td_engine_model LABELS engine)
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
# The kernels' AVX2 clones as a CPU without AVX-512 picks them (target_clones dispatch, not forced):
# the fast-path tests under qemu's emulation of a Haswell CPU (qemu-user, from scripts/install-deps.sh).
# The two shape sweeps are left out: emulated they take a minute and a half, and the AVX2 GEMM kernel
# already runs them natively above.
find_program(QEMU_X86_64 qemu-x86_64)
if(QEMU_X86_64)
  add_test(NAME test_engine_fast_kernels_qemu_haswell
           COMMAND ${QEMU_X86_64} -cpu Haswell $<TARGET_FILE:test_engine_model>
                   --gtest_filter=FastOps.*:FastKernels.*:-FastOps.LinearMatchesLibTorchOverShapes:FastKernels.PackedLinearMatchesReferenceOverShapes)
  set_tests_properties(test_engine_fast_kernels_qemu_haswell PROPERTIES LABELS engine TIMEOUT 300
    ENVIRONMENT "OMP_NUM_THREADS=2;TD_EXPECT_GEMM_ISA=avx2")
else()
  message(STATUS "qemu-x86_64 not found: the AVX2-clone test under emulation is skipped")
endif()
