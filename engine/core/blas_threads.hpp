// Keeps OpenBLAS single-threaded next to LibTorch's OpenMP pool: the two pools hand the same two cores
// back and forth on every op (measured: small encoder 41 ms -> 9 ms, paper DiT step 14 ms -> 4 ms).
#pragma once

namespace td::engine {

// Sets OpenBLAS's own thread count (default 1, or $TD_BLAS_THREADS) when OpenBLAS is the loaded BLAS;
// a no-op otherwise. Returns the count set, or 0 when no OpenBLAS was found. Idempotent.
int configureBlasThreads();

}  // namespace td::engine
