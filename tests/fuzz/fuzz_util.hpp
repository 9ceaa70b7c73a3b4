// Helpers shared by the fuzz targets: a private scratch folder (tmpfs when there is one) for readers
// that take a path, so the fuzzed bytes go through the same file boundary as the CLI's inputs.
#pragma once
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

namespace td::fuzz {

inline const std::filesystem::path& scratchDir() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
    const std::filesystem::path d = base / ("td_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

// Writes the input to `relative` inside the scratch folder and returns the full path.
inline std::string writeInput(const std::string& relative, const uint8_t* data, size_t size) {
  const std::filesystem::path p = scratchDir() / relative;
  std::filesystem::create_directories(p.parent_path());
  std::FILE* f = std::fopen(p.c_str(), "wb");
  if (!f) std::abort();  // the harness itself failed, not the code under test
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return p.string();
}

}  // namespace td::fuzz
