// Crash-safe file writes: write to a temporary name in the same folder, then rename over the target.
#pragma once
#include <functional>
#include <string>

namespace td::engine {

// Writes `bytes` to `path` atomically (temp file + fsync + rename). Throws td::engine::Error.
void writeFileAtomic(const std::string& path, const std::string& bytes);

// Calls `writer(tmpPath)` to produce the file, then renames it onto `path`. On any exception the
// temporary is removed and the old `path` (if any) is left untouched.
void writeFileAtomicWith(const std::string& path, const std::function<void(const std::string&)>& writer);

// Reads a whole file; throws InputError naming the file when it cannot be read.
std::string readFile(const std::string& path);

}  // namespace td::engine
