// The studio's persisted settings: last dataset and checkpoints, sampling parameters, open panels,
// window size; one JSON file next to the ImGui layout (imgui.ini), both written temp + rename.
#pragma once
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "studio/view_state.hpp"

namespace td::app {

using td::studio::PlanParams;

struct StudioSettings {
  std::string dataDir;
  std::vector<std::string> checkpoints;
  PlanParams params;
  std::map<std::string, bool> panelsOpen;  // panel name -> open
  int windowWidth = 1600, windowHeight = 900;
  std::string colorBy = "sample";
  std::vector<td::studio::RecentFile> recent;  // File > Open's recent list, most recent first
};

// The settings folder: $TD_STUDIO_CONFIG_DIR, else $XDG_CONFIG_HOME/trajdiff, else
// ~/.config/trajdiff.
std::string defaultSettingsDir();

// Reads DIR/studio.json; a missing file gives the defaults, a broken one throws InputError naming
// the file and the field.
StudioSettings loadSettings(const std::string& dir);
void saveSettings(const std::string& dir, const StudioSettings& s);
nlohmann::json settingsToJson(const StudioSettings& s);
StudioSettings settingsFromJson(const nlohmann::json& j, const std::string& file);

// ImGui's layout: read once at start, written atomically at exit (io.IniFilename stays null so
// ImGui never writes a half file itself).
void loadImGuiLayout(const std::string& dir);
void saveImGuiLayout(const std::string& dir);

}  // namespace td::app
