// OpenBLAS thread control through dlsym, so nothing links against OpenBLAS directly.
#include "engine/core/blas_threads.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>

namespace td::engine {

int configureBlasThreads() {
  using SetFn = void (*)(int);
  auto fn = reinterpret_cast<SetFn>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (!fn) return 0;
  int n = 1;
  if (const char* env = std::getenv("TD_BLAS_THREADS")) n = std::max(1, std::atoi(env));
  fn(n);
  return n;
}

}  // namespace td::engine
