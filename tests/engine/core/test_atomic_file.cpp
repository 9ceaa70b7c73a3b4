// Atomic writes leave the old file intact when the writer fails, and reads name the missing file.
#include <gtest/gtest.h>

#include <filesystem>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"

namespace fs = std::filesystem;
using namespace td::engine;

TEST(AtomicFile, WriteReadAndFailureKeepsOld) {
  fs::path dir = fs::temp_directory_path() / "td_atomic_test";
  fs::remove_all(dir);
  const std::string p = (dir / "sub" / "f.txt").string();
  writeFileAtomic(p, "hello");
  EXPECT_EQ(readFile(p), "hello");
  EXPECT_THROW(writeFileAtomicWith(p, [](const std::string&) { throw Error("boom"); }), Error);
  EXPECT_EQ(readFile(p), "hello");
  int files = 0;
  for (auto& e : fs::directory_iterator(dir / "sub")) (void)e, ++files;
  EXPECT_EQ(files, 1);  // no temporary left behind
  try {
    readFile((dir / "missing.bin").string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.bin"), std::string::npos);
  }
  fs::remove_all(dir);
}
