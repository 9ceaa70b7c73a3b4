// `trajdiff gen`: generates a synthetic NAVSIM-shaped dataset (resumable, byte-identical per seed).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "engine/core/dir_lock.hpp"
#include "engine/core/error.hpp"
#include "engine/core/log.hpp"
#include "engine/core/progress.hpp"
#include "engine/data/dataset.hpp"
#include "engine/data/sensor_preset.hpp"
#include "engine/world/log_generator.hpp"
#include "renderers/sensor/sensor_renderer.hpp"

namespace td::app {
namespace fs = std::filesystem;
namespace data = td::engine::data;
namespace world = td::engine::world;

namespace {
std::vector<double> parseRatios(const std::string& s) {
  std::vector<double> r;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      r.push_back(std::stod(item, &used));
      if (used != item.size() || !std::isfinite(r.back())) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw engine::UsageError("--split-ratios: '" + item + "' is not a finite number");
    }
  }
  if (r.size() != 3) throw engine::UsageError("--split-ratios needs three numbers train,val,test");
  double sum = 0;
  for (double v : r) {
    if (v < 0) throw engine::UsageError("--split-ratios: negative ratio");
    sum += v;
  }
  if (sum <= 0) throw engine::UsageError("--split-ratios: ratios sum to zero");
  for (double& v : r) v /= sum;
  return r;
}

// Largest --logs: names stay log_%04d-sortable up to here, and the dataset.json log list stays small.
constexpr long long kMaxLogs = 100000;

// `out` may be resumed only when it is this very dataset: its dataset.json has the same seed, preset
// and settings. A folder without dataset.json must be empty (apart from the lock file): gen writes
// dataset.json before anything else, so log folders without it were not written by this generation
// (and may not be deleted or relabelled with another seed).
void checkOutputFolder(const std::string& out, const data::DatasetInfo& info) {
  if (fs::exists(fs::path(out) / "dataset.json")) {
    const data::DatasetInfo old = data::readDatasetInfo(out);
    if (old.seed != info.seed || old.preset != info.preset || old.settings != info.settings)
      throw engine::UsageError(out + " holds a dataset generated with other settings (seed " +
                               std::to_string(old.seed) + ", config " + old.preset +
                               ", or other logs/ratios/duration); use a new --out");
    return;
  }
  for (const auto& e : fs::directory_iterator(out)) {
    const std::string name = e.path().filename().string();
    if (name == engine::kDirLockName) continue;
    throw engine::UsageError(out + " is not empty and has no dataset.json, so it is not a dataset that `trajdiff gen` "
                             "can resume (it holds '" + name + "'); gen never deletes or relabels files it did not "
                             "write: use a new or empty --out");
  }
}

// True when every sensor file a finished log.json names is on disk and whole: each JPEG starts with
// the SOI and ends with the EOI marker, each LiDAR file is a whole number of float32 x, y, z, i points.
// A log that fails is regenerated rather than kept.
bool logFilesComplete(const data::Log& log, const std::string& folder, std::string& problem) {
  auto tail = [](const fs::path& p, std::uintmax_t size, unsigned char out[2]) {
    std::ifstream in(p, std::ios::binary);
    in.seekg(static_cast<std::streamoff>(size - 2));
    in.read(reinterpret_cast<char*>(out), 2);
    return static_cast<bool>(in);
  };
  for (const auto& f : log.frames) {
    for (const auto& cam : f.cameraFiles) {
      const fs::path p = fs::path(folder) / cam;
      std::error_code ec;
      const std::uintmax_t size = fs::file_size(p, ec);
      unsigned char head[2] = {0, 0}, end[2] = {0, 0};
      if (!ec && size >= 4) {
        std::ifstream in(p, std::ios::binary);
        in.read(reinterpret_cast<char*>(head), 2);
      }
      if (ec || size < 4 || head[0] != 0xFF || head[1] != 0xD8 || !tail(p, size, end) || end[0] != 0xFF ||
          end[1] != 0xD9) {
        problem = cam + (ec ? " is missing" : " is not a whole JPEG");
        return false;
      }
    }
    std::error_code ec;
    const std::uintmax_t size = fs::file_size(fs::path(folder) / f.lidarFile, ec);
    if (ec || size % (4 * sizeof(float)) != 0) {
      problem = f.lidarFile + (ec ? " is missing" : " is not a whole number of x, y, z, i points");
      return false;
    }
  }
  return true;
}
}  // namespace

int cmdGen(int argc, char** argv) {
  Args args(argc, argv, 1, {"quiet"});
  if (args.help()) {
    std::cout << "usage: trajdiff gen --out DIR --logs N --seed S [--config small|paper|tiny]\n"
                 "                    [--split-ratios 0.8,0.1,0.1] [--duration SECONDS] [--quiet]\n"
                 "  Simulates N synthetic logs (10 Hz, frames kept at 2 Hz), renders the three front cameras\n"
                 "  and ray-casts the LiDAR at the preset's size, writes the dataset (docs/data-format.md)\n"
                 "  and prints the scenario statistics. Same seed -> same bytes. Re-running on an\n"
                 "  interrupted DIR keeps finished logs (every sensor file present and whole) and redoes\n"
                 "  the others. DIR is locked while gen runs (a second process into it fails, naming the\n"
                 "  first); a DIR that is not this dataset (other seed/config/settings, or files without\n"
                 "  a dataset.json) is refused and left untouched. --logs is at most 100000.\n";
    return 0;
  }
  args.allowOnly({"out", "logs", "seed", "config", "split-ratios", "duration", "quiet"});
  const std::string out = args.require("out");
  const int nLogs = args.getInt("logs", -1, 1, kMaxLogs);
  const std::string seedText = args.require("seed");
  uint64_t seed = 0;
  try {
    size_t used = 0;
    seed = std::stoull(seedText, &used);
    if (used != seedText.size()) throw std::invalid_argument(seedText);
  } catch (const std::exception&) {
    throw engine::UsageError("--seed must be a non-negative integer");
  }
  const data::SensorPreset preset = data::sensorPreset(args.get("config", "small"));
  const auto ratios = parseRatios(args.get("split-ratios", "0.8,0.1,0.1"));
  const double duration = args.getDouble("duration", 20.0);
  if (duration < 7.0 || duration > 600) throw engine::UsageError("--duration must be in [7, 600] s (a scene spans 6.5 s)");

  data::DatasetInfo info;
  info.seed = seed;
  info.preset = preset.name;
  info.settings = {{"logs", nLogs}, {"duration_s", duration}, {"sim_hz", 10}, {"frame_hz", 2},
                   {"split_ratios", ratios}, {"camera", {preset.cameraWidth, preset.cameraHeight}},
                   {"lidar_bins", preset.lidarBins}, {"lidar_beams", preset.lidarBeams},
                   {"lidar_azimuth_steps", preset.lidarAzimuthSteps}, {"lidar_max_range_m", preset.lidarMaxRange},
                   {"lidar_split_height_m", world::kLidarSplitHeight}, {"world_version", world::kWorldVersion},
                   {"generator", "trajdiff gen 0.2.0"}};
  for (int i = 0; i < nLogs; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "log_%04d", i);
    info.logs.push_back(name);
  }
  // One writer per folder (a second `gen` into it fails here, naming this one), and resuming only into
  // a folder generated with the very same settings.
  const engine::DirLock lock(out);
  checkOutputFolder(out, info);
  for (const char* s : data::kSplitNames) info.splits[s] = {};
  data::writeDatasetInfo(out, info);

  const int nTrain = static_cast<int>(std::lround(nLogs * ratios[0]));
  const int nVal = std::min(nLogs - nTrain, static_cast<int>(std::lround(nLogs * ratios[1])));
  auto splitOf = [&](int i) { return i < nTrain ? "train" : (i < nTrain + nVal ? "val" : "test"); };

  auto renderer = td::render::makeOsmesaCameraRenderer();
  world::GenerateOptions opt;
  opt.preset = preset;
  opt.world.duration = duration;
  opt.renderer = renderer.get();
  const int framesPerLog = static_cast<int>(std::lround(duration * 2)) + 1;
  engine::ProgressBar bar(static_cast<int64_t>(nLogs) * framesPerLog, "gen", !args.has("quiet"));
  int64_t done = 0;
  int reused = 0;
  std::vector<world::LogSummary> summaries;
  for (int i = 0; i < nLogs; ++i) {
    const std::string& name = info.logs[static_cast<size_t>(i)];
    std::shared_ptr<const data::Log> existing;
    if (fs::exists(data::logJsonPath(out, name))) {
      try {
        existing = data::readLog(out, name);
        std::string problem;
        if (!logFilesComplete(*existing, (fs::path(out) / name).string(), problem)) {
          TD_WARN("redoing " << name << ": " << problem);
          existing.reset();
        }
      } catch (const engine::Error& e) {
        TD_WARN("redoing " << name << ": " << e.what());
      }
    }
    if (existing) {
      summaries.push_back(world::summarizeLog(*existing));
      ++reused;
      done += framesPerLog;
      bar.update(done, name + " (kept)");
      continue;
    }
    // A partial log (no valid log.json): start it again from nothing.
    fs::remove_all(fs::path(out) / name);
    opt.onFrame = [&](int f) { bar.update(done + f, name); };
    summaries.push_back(world::generateLog(out, name, world::logSeed(seed, i), opt));
    done += framesPerLog;
  }
  bar.finish();

  // Splits, scene token lists and the scenario mix.
  nlohmann::json mix = nlohmann::json::object();
  std::map<std::string, std::vector<std::string>> tokens;
  for (int i = 0; i < nLogs; ++i) {
    const auto& s = summaries[static_cast<size_t>(i)];
    const std::string split = splitOf(i);
    info.splits[split].push_back(s.name);
    tokens[split].insert(tokens[split].end(), s.sceneTokens.begin(), s.sceneTokens.end());
    auto& m = mix[split];
    if (m.is_null()) m = {{"logs", 0}, {"scenes", 0}, {"log_scenarios", nlohmann::json::object()}, {"scene_tags", nlohmann::json::object()}};
    m["logs"] = m.value("logs", 0) + 1;
    m["scenes"] = m.value("scenes", 0) + static_cast<int>(s.sceneTokens.size());
    m["log_scenarios"][s.scenario] = m["log_scenarios"].value(s.scenario, 0) + 1;
    for (const auto& [tag, n] : s.sceneTags) m["scene_tags"][tag] = m["scene_tags"].value(tag, 0) + n;
  }
  for (const char* s : data::kSplitNames) data::writeSplitFile(out, s, tokens[s]);
  info.scenarioMix = mix;
  data::writeDatasetInfo(out, info);

  std::cout << "dataset " << out << ": " << nLogs << " logs (" << reused << " kept from an earlier run), preset "
            << preset.name << ", seed " << seed << "\n";
  for (const char* s : data::kSplitNames) {
    if (!mix.contains(s)) {
      std::cout << "  " << s << ": 0 logs\n";
      continue;
    }
    const auto& m = mix[s];
    std::cout << "  " << s << ": " << m["logs"].get<int>() << " logs, " << m["scenes"].get<int>() << " scenes\n    log scenarios:";
    for (const auto& [k, v] : m["log_scenarios"].items()) std::cout << " " << k << "=" << v.get<int>();
    std::cout << "\n    scene tags:";
    for (const auto& [k, v] : m["scene_tags"].items()) std::cout << " " << k << "=" << v.get<int>();
    std::cout << "\n";
  }
  return 0;
}

}  // namespace td::app
