// The in-app file browser (see file_browser.hpp).
#include "panels/file_browser.hpp"

#include <algorithm>
#include <cstring>
#include <filesystem>

#include "panels/probe.hpp"

namespace td::panels {

namespace fs = std::filesystem;

std::vector<DirEntry> listDirectory(const std::string& dir,
                                    const std::vector<std::string>& extensions, std::string& error) {
  std::vector<DirEntry> folders, files;
  error.clear();
  std::error_code ec;
  fs::directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec);
  if (ec) {
    error = "cannot list '" + dir + "': " + ec.message();
    return {};
  }
  for (const auto& e : it) {
    const std::string name = e.path().filename().string();
    if (name.empty() || name[0] == '.') continue;
    std::error_code te;
    if (e.is_directory(te)) {
      folders.push_back({name, true});
    } else if (extensions.empty() ||
               std::any_of(extensions.begin(), extensions.end(), [&](const std::string& x) {
                 return name.size() >= x.size() && name.compare(name.size() - x.size(), x.size(), x) == 0;
               })) {
      files.push_back({name, false});
    }
  }
  auto byName = [](const DirEntry& a, const DirEntry& b) { return a.name < b.name; };
  std::sort(folders.begin(), folders.end(), byName);
  std::sort(files.begin(), files.end(), byName);
  folders.insert(folders.end(), files.begin(), files.end());
  return folders;
}

namespace {
const char* kindName(FileBrowser::Kind k) {
  switch (k) {
    case FileBrowser::Kind::kDataset: return "dataset";
    case FileBrowser::Kind::kCheckpoint: return "checkpoint";
    case FileBrowser::Kind::kRun: return "run";
  }
  return "";
}
// What each kind opens: a dataset folder (dataset.json inside), a checkpoint file, a run folder or
// its train.jsonl.
std::vector<std::string> extensionsOf(FileBrowser::Kind k) {
  switch (k) {
    case FileBrowser::Kind::kDataset: return {"dataset.json"};
    case FileBrowser::Kind::kCheckpoint: return {".ckpt", ".pt", ".pth"};
    case FileBrowser::Kind::kRun: return {".jsonl"};
  }
  return {};
}
}  // namespace

void FileBrowser::open(Kind kind, const std::string& startDir) {
  m_kind = kind;
  m_open = true;
  std::error_code ec;
  m_dir = startDir.empty() ? fs::current_path(ec).string() : startDir;
  if (fs::is_regular_file(m_dir, ec)) m_dir = fs::path(m_dir).parent_path().string();
  std::snprintf(m_path, sizeof m_path, "%s", m_dir.c_str());
  m_entries = listDirectory(m_dir, extensionsOf(kind), m_error);
}

void FileBrowser::choose(const std::string& path, CommandQueue& q) {
  switch (m_kind) {
    case Kind::kDataset: q.push(cmd::OpenDataset{path}); break;
    case Kind::kCheckpoint: q.push(cmd::LoadCheckpoint{path}); break;
    case Kind::kRun: q.push(cmd::LoadRun{path}); break;
  }
  m_open = false;
}

void FileBrowser::draw(const Session& s, CommandQueue& q) {
  if (!m_open) return;
  const ImGuiIO& io = ImGui::GetIO();
  const ImVec2 size{std::min(640.0f, io.DisplaySize.x - 20), std::min(460.0f, io.DisplaySize.y - 40)};
  ImGui::SetNextWindowPos({io.DisplaySize.x * 0.5f, io.DisplaySize.y * 0.5f}, ImGuiCond_Appearing,
                          {0.5f, 0.5f});
  ImGui::SetNextWindowSize(size, ImGuiCond_Appearing);
  const std::string title = std::string("Open ") + kindName(m_kind) + "###Open";
  if (!ImGui::Begin(title.c_str(), &m_open, ImGuiWindowFlags_NoSavedSettings)) {
    ImGui::End();
    return;
  }
  auto go = [&](const std::string& dir) {
    m_dir = fs::path(dir).lexically_normal().string();
    std::snprintf(m_path, sizeof m_path, "%s", m_dir.c_str());
    m_entries = listDirectory(m_dir, extensionsOf(m_kind), m_error);
  };
  if (ImGui::Button("Up")) go(fs::path(m_dir).parent_path().string());
  probe("up");
  ImGui::SameLine();
  ImGui::SetNextItemWidth(-70);
  const bool entered =
      ImGui::InputText("##path", m_path, sizeof m_path, ImGuiInputTextFlags_EnterReturnsTrue);
  probe("path");
  ImGui::SameLine();
  const bool openPressed = ImGui::Button("Open");
  probe("open");
  if (entered || openPressed) {
    std::error_code ec;
    const std::string p = m_path;
    if (fs::is_directory(p, ec) && m_kind != Kind::kDataset && m_kind != Kind::kRun)
      go(p);
    else
      choose(p, q);
  }
  if (!m_error.empty()) ImGui::TextColored({1, 0.5f, 0.4f, 1}, "%s", m_error.c_str());
  // Recent entries of this kind first.
  bool anyRecent = false;
  for (const auto& r : s.recent())
    if (r.kind == kindName(m_kind)) {
      if (!anyRecent) ImGui::TextDisabled("recent"), anyRecent = true;
      if (ImGui::Selectable((r.path + "##recent").c_str())) {
        choose(r.path, q);
        break;
      }
    }
  if (anyRecent) ImGui::Separator();
  ImGui::BeginChild("entries");
  for (size_t i = 0; i < m_entries.size() && m_open; ++i) {
    const auto& e = m_entries[i];
    const std::string label = (e.folder ? "[dir] " : "      ") + e.name + "##e" + std::to_string(i);
    if (ImGui::Selectable(label.c_str(), false, ImGuiSelectableFlags_AllowDoubleClick)) {
      const std::string full = (fs::path(m_dir) / e.name).string();
      std::snprintf(m_path, sizeof m_path, "%s", full.c_str());
      if (ImGui::IsMouseDoubleClicked(ImGuiMouseButton_Left)) {
        if (e.folder)
          go(full);
        else if (m_kind == Kind::kDataset)
          choose(m_dir, q);  // dataset.json picked: its folder is the dataset
        else
          choose(full, q);
      }
    }
    probe("entry" + std::to_string(i));
  }
  ImGui::EndChild();
  ImGui::End();
}

}  // namespace td::panels
