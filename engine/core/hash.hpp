// FNV-1a, 64 bits: a small, stable hash of raw bytes (cache keys, per-scene seeds). Not for security.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace td::engine {

struct Fnv1a {
  static constexpr uint64_t kOffset = 0xcbf29ce484222325ull, kPrime = 0x100000001b3ull;
  uint64_t h = kOffset;
  void bytes(const void* p, size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ c[i]) * kPrime;
  }
  // The object representation of a trivially copyable value (padding included: hash plain fields).
  template <class T>
  void value(const T& v) {
    bytes(&v, sizeof v);
  }
  void text(std::string_view s) { bytes(s.data(), s.size()); }
};

}  // namespace td::engine
