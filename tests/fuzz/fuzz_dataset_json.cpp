// libFuzzer target: dataset.json through readDatasetInfo (the first file every command reads from a
// dataset folder). Any input must either load or throw td::engine::InputError naming the file.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "engine/core/error.hpp"
#include "engine/data/dataset.hpp"
#include "tests/fuzz/fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string file = td::fuzz::writeInput("ds/dataset.json", data, size);
  try {
    const td::engine::data::DatasetInfo info = td::engine::data::readDatasetInfo((td::fuzz::scratchDir() / "ds").string());
    for (const auto& [split, logs] : info.splits)
      if (logs.size() > info.logs.size()) std::abort();
  } catch (const td::engine::InputError& e) {
    if (e.file() != file) std::abort();
  }
  return 0;
}
