// Durable folder updates (implemented in atomic_file.cpp): fsync of a folder, and an atomic symlink swap
// that commits a new folder in one rename (the trainer's RUN/last).
#pragma once
#include <string>

namespace td::engine {

// fsync()s a directory, so a rename or a new entry in it survives a power cut. Throws InputError.
void fsyncDirectory(const std::string& dir);

// Points the symlink `link` at `target` (a relative name) atomically: a new link under a temporary name,
// renamed over `link` (whatever was there: an older link or a regular file), then the folder fsynced.
void replaceWithSymlink(const std::string& link, const std::string& target);

}  // namespace td::engine
