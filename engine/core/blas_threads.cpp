// OpenBLAS thread control through dlsym, so nothing links against OpenBLAS directly.
#include "engine/core/blas_threads.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>

namespace td::engine {

namespace {
template <class Fn>
Fn symbol(const char* name) {
  return reinterpret_cast<Fn>(dlsym(RTLD_DEFAULT, name));
}
}  // namespace

bool setBlasThreads(int n) {
  auto fn = symbol<void (*)(int)>("openblas_set_num_threads");
  if (!fn) return false;
  fn(std::max(1, n));
  return true;
}

int configureBlasThreads() {
  int n = 1;
  if (const char* env = std::getenv("TD_BLAS_THREADS")) n = std::max(1, std::atoi(env));
  return setBlasThreads(n) ? n : 0;
}

std::string blasDescription() {
  auto corename = symbol<char* (*)()>("openblas_get_corename");
  if (!corename) return "";
  return std::string("OpenBLAS ") + (corename() ? corename() : "?");
}

}  // namespace td::engine
