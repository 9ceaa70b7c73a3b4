// The studio's persisted settings (see settings.hpp).
#include "app/settings.hpp"

#include <imgui.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/runtime/planner.hpp"

namespace td::app {

using td::engine::InputError;
using json = nlohmann::json;

std::string defaultSettingsDir() {
  if (const char* d = std::getenv("TD_STUDIO_CONFIG_DIR"); d && *d) return d;
  if (const char* x = std::getenv("XDG_CONFIG_HOME"); x && *x) return std::string(x) + "/trajdiff";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.config/trajdiff";
  return ".trajdiff";
}

json settingsToJson(const StudioSettings& s) {
  json j;
  j["version"] = 1;
  j["data"] = s.dataDir;
  j["checkpoints"] = s.checkpoints;
  j["params"] = {{"k", s.params.k},       {"steps", s.params.steps},
                 {"eta", s.params.eta},   {"seed", s.params.seed},
                 {"noise_scale", s.params.noiseScale},
                 {"command", s.params.command}, {"speed", s.params.speed},
                 {"precision", s.params.precision}};
  j["panels"] = s.panelsOpen;
  j["window"] = {s.windowWidth, s.windowHeight};
  j["color_by"] = s.colorBy;
  j["recent"] = json::array();
  for (const auto& r : s.recent) j["recent"].push_back({{"kind", r.kind}, {"path", r.path}});
  return j;
}

StudioSettings settingsFromJson(const json& j, const std::string& file) {
  StudioSettings s;
  if (!j.is_object()) throw InputError(file, "not a JSON object");
  auto field = [&](const char* name) -> std::string { return std::string("field '") + name + "'"; };
  try {
    if (j.contains("data")) s.dataDir = j.at("data").get<std::string>();
    if (j.contains("checkpoints")) s.checkpoints = j.at("checkpoints").get<std::vector<std::string>>();
    if (j.contains("params")) {
      const json& p = j.at("params");
      s.params.k = p.value("k", s.params.k);
      s.params.steps = p.value("steps", s.params.steps);
      s.params.eta = p.value("eta", s.params.eta);
      s.params.noiseScale = p.value("noise_scale", s.params.noiseScale);
      s.params.seed = p.value("seed", s.params.seed);
      s.params.command = p.value("command", s.params.command);
      s.params.speed = p.value("speed", s.params.speed);
      s.params.precision = p.value("precision", s.params.precision);
    }
    if (j.contains("panels")) s.panelsOpen = j.at("panels").get<std::map<std::string, bool>>();
    if (j.contains("window")) {
      const auto w = j.at("window").get<std::vector<int>>();
      if (w.size() != 2 || w[0] < 64 || w[1] < 64 || w[0] > 16384 || w[1] > 16384)
        throw InputError(file, field("window") + " must be [width, height] in 64..16384");
      s.windowWidth = w[0];
      s.windowHeight = w[1];
    }
    if (j.contains("color_by")) s.colorBy = j.at("color_by").get<std::string>();
    if (j.contains("recent"))
      for (const auto& r : j.at("recent"))
        s.recent.push_back({r.at("kind").get<std::string>(), r.at("path").get<std::string>()});
  } catch (const json::exception& e) {
    throw InputError(file, std::string("bad settings: ") + e.what());
  }
  if (s.params.k < 1 || s.params.k > td::studio::kMaxSamples)
    throw InputError(file, field("params.k") + " must be 1.." + std::to_string(td::studio::kMaxSamples));
  const auto& precisions = engine::runtime::precisionNames();
  if (std::find(precisions.begin(), precisions.end(), s.params.precision) == precisions.end())
    throw InputError(file, field("params.precision") + " must be fp32 or bf16");
  if (!(s.params.noiseScale > 0) && s.params.noiseScale != -1.0)
    throw InputError(file, field("params.noise_scale") + " must be > 0 (or -1 for the model's)");
  return s;
}

StudioSettings loadSettings(const std::string& dir) {
  const std::string file = dir + "/studio.json";
  if (!std::filesystem::exists(file)) return {};
  json j;
  try {
    j = json::parse(td::engine::readFile(file));
  } catch (const json::exception& e) {
    throw InputError(file, std::string("not valid JSON: ") + e.what());
  }
  return settingsFromJson(j, file);
}

void saveSettings(const std::string& dir, const StudioSettings& s) {
  std::filesystem::create_directories(dir);
  td::engine::writeFileAtomic(dir + "/studio.json", settingsToJson(s).dump(2) + "\n");
}

void loadImGuiLayout(const std::string& dir) {
  const std::string file = dir + "/imgui.ini";
  if (!std::filesystem::exists(file)) return;
  const std::string text = td::engine::readFile(file);
  ImGui::LoadIniSettingsFromMemory(text.data(), text.size());
}

void saveImGuiLayout(const std::string& dir) {
  std::filesystem::create_directories(dir);
  size_t n = 0;
  const char* text = ImGui::SaveIniSettingsToMemory(&n);
  td::engine::writeFileAtomic(dir + "/imgui.ini", std::string(text, n));
}

}  // namespace td::app
