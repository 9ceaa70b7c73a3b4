// File > Open dataset / checkpoint / run: an in-app file browser (one folder's sub-folders and
// matching files, a path field, Up, the recent list) that sends OpenDataset / LoadCheckpoint /
// LoadRun to the session.
#pragma once
#include <string>
#include <vector>

#include "panels/panel.hpp"

namespace td::panels {

struct DirEntry {
  std::string name;
  bool folder = false;
};
// The sub-folders, then the files whose name ends in one of `extensions` (all files when empty), of
// `dir`, each group sorted by name, hidden entries left out. On failure: empty, `error` says why.
std::vector<DirEntry> listDirectory(const std::string& dir,
                                    const std::vector<std::string>& extensions, std::string& error);

class FileBrowser {
 public:
  enum class Kind { kDataset, kCheckpoint, kRun };
  // Opens the browser for `kind` in `startDir` (the current directory when empty).
  void open(Kind kind, const std::string& startDir);
  // The browser window while open; choosing pushes the command and closes it.
  void draw(const Session& s, CommandQueue& q);

 private:
  void choose(const std::string& path, CommandQueue& q);
  Kind m_kind = Kind::kDataset;
  bool m_open = false;
  std::string m_dir;
  char m_path[1024] = "";
  std::vector<DirEntry> m_entries;
  std::string m_error;
};

}  // namespace td::panels
