// Keeps OpenBLAS single-threaded next to LibTorch's OpenMP pool: the two pools hand the same two cores
// back and forth on every op (measured: small encoder 41 ms -> 9 ms, paper DiT step 14 ms -> 4 ms).
// The model's inference products use both cores by splitting over LibTorch's threads instead
// (engine/model/fast_ops.hpp).
#pragma once

#include <string>

namespace td::engine {

// Sets OpenBLAS's own thread count (default 1, or $TD_BLAS_THREADS) when OpenBLAS is the loaded BLAS;
// a no-op otherwise. Returns the count set, or 0 when no OpenBLAS was found. Idempotent.
int configureBlasThreads();

// Sets OpenBLAS's thread count to n; returns false when OpenBLAS is not loaded.
bool setBlasThreads(int n);

// The loaded BLAS for reports: "OpenBLAS <kernel core>", or "" when it is not OpenBLAS (an official
// LibTorch build brings MKL).
std::string blasDescription();

}  // namespace td::engine
