// libFuzzer target: the PCD reader (engine/data/pcd.cpp). Any input must either decode or throw
// td::engine::InputError naming the file; anything else (another exception, a crash, a sanitizer
// report, an allocation beyond -rss_limit_mb) is a finding.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "engine/core/error.hpp"
#include "engine/data/pcd.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    const td::engine::data::PcdPoints p = td::engine::data::parsePcd(bytes, "fuzz.pcd");
    // What the importer relies on: 4 floats per point, finite x, y, z, at most POINTS records.
    if (p.xyzi.size() % 4 != 0) std::abort();
    if (p.size() + p.droppedNonFinite != static_cast<size_t>(p.header.points)) std::abort();
    for (size_t i = 0; i < p.size(); ++i)
      if (!std::isfinite(p.xyzi[4 * i]) || !std::isfinite(p.xyzi[4 * i + 1]) || !std::isfinite(p.xyzi[4 * i + 2]))
        std::abort();
  } catch (const td::engine::InputError& e) {
    if (e.file() != "fuzz.pcd") std::abort();
  }
  return 0;
}
