// libFuzzer target: a log's JSON (DIR/<log>/log.json) through the dataset reader (readLog: JSON
// parse, field-by-field validation) and the NAVSIM scene slicing that eval and the studio run on it.
// Any input must either load or throw td::engine::InputError naming the file.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "engine/core/error.hpp"
#include "engine/data/dataset.hpp"
#include "engine/data/scene.hpp"
#include "tests/fuzz/fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace d = td::engine::data;
  const std::string file = td::fuzz::writeInput("log_0000/log.json", data, size);
  try {
    const auto log = d::readLog(td::fuzz::scratchDir().string(), "log_0000");
    for (int first : d::sliceScenes(*log)) {
      d::Scene s;
      s.log = log;
      s.firstFrame = first;
      if (s.current().token.empty()) std::abort();
    }
    // What was read writes back and reads again to the same log (the generator's resume relies on it).
    const nlohmann::json again = d::logToJson(*log);
    const d::Log back = d::logFromJson(again, file);
    if (back.frames.size() != log->frames.size() || back.map.lanes.size() != log->map.lanes.size()) std::abort();
  } catch (const td::engine::InputError& e) {
    if (e.file() != file) std::abort();
  }
  return 0;
}
