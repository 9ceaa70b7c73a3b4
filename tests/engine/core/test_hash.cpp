// engine/core/hash.hpp: FNV-1a 64 against the published test vectors (Fowler/Noll/Vo).
#include <gtest/gtest.h>

#include <cstdint>

#include "engine/core/hash.hpp"

using td::engine::Fnv1a;

namespace {
uint64_t of(const char* s) {
  Fnv1a f;
  f.text(s);
  return f.h;
}
}  // namespace

TEST(Fnv1a, PublishedVectors) {
  EXPECT_EQ(of(""), 0xcbf29ce484222325ull);
  EXPECT_EQ(of("a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(of("foobar"), 0x85944171f73967e8ull);
}

TEST(Fnv1a, BytesAndValuesChain) {
  Fnv1a a, b;
  a.text("foo");
  a.text("bar");
  b.bytes("foobar", 6);
  EXPECT_EQ(a.h, b.h);
  Fnv1a c, d;
  const uint32_t v = 0x01020304u;
  c.value(v);
  d.bytes(&v, sizeof v);
  EXPECT_EQ(c.h, d.h);
  EXPECT_NE(c.h, Fnv1a{}.h);
}
