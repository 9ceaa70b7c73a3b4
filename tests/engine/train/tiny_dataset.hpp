// Test fixture: a tiny generated dataset (engine/world logs at the tiny preset) shared by the trainer
// tests, made once per build folder. Cameras come from a small ground-plane ray caster (a checkerboard
// in world coordinates under a sky) because the OpenGL renderer lives outside the engine.
#pragma once
#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <string>
#include <thread>
#include <fstream>
#include <map>
#include <unistd.h>

#include "engine/data/dataset.hpp"
#include "engine/data/sensor_preset.hpp"
#include "engine/world/log_generator.hpp"

namespace td::test {

class CheckerRenderer : public engine::world::CameraRenderer {
 public:
  engine::world::CameraImage render(const engine::world::WorldSnapshot&, const engine::Pose2& ego,
                                    const engine::world::CameraModel& cam) override {
    engine::world::CameraImage img;
    img.width = cam.width, img.height = cam.height;
    img.rgb.resize(size_t(cam.width) * cam.height * 3);
    img.depth.assign(size_t(cam.width) * cam.height, INFINITY);
    const Eigen::Matrix3d Kinv = cam.K.inverse();
    const Eigen::Matrix3d R = cam.camToEgo.block<3, 3>(0, 0);
    const Eigen::Vector3d o = cam.camToEgo.block<3, 1>(0, 3);
    for (int v = 0; v < cam.height; ++v)
      for (int u = 0; u < cam.width; ++u) {
        const Eigen::Vector3d d = R * (Kinv * Eigen::Vector3d(u + 0.5, v + 0.5, 1.0));
        uint8_t* px = &img.rgb[(size_t(v) * cam.width + u) * 3];
        if (d.z() >= -1e-6) {
          px[0] = 90, px[1] = 140, px[2] = 210;
          continue;
        }
        const double s = -o.z() / d.z();
        const Eigen::Vector2d g = ego.apply(Eigen::Vector2d(o.x() + s * d.x(), o.y() + s * d.y()));
        const bool dark = (int(std::floor(g.x() / 4.0)) + int(std::floor(g.y() / 4.0))) % 2 == 0;
        px[0] = dark ? 60 : 160, px[1] = dark ? 70 : 170, px[2] = dark ? 50 : 140;
      }
    return img;
  }
};

// Makes (once) a dataset of `logs` logs of `duration` seconds at `preset`: the first logs train, the
// last one val. Returns its folder (under the build folder).
inline std::string generatedDataset(const std::string& preset, int logs, double duration) {
  namespace fs = std::filesystem;
  namespace data = engine::data;
  const std::string dir = std::string(TD_BINARY_DIR) + "/test_data/train_" + preset + "_" + std::to_string(logs) +
                          "_" + std::to_string(int(duration));
  if (fs::exists(fs::path(dir) / "ready")) return dir;
  const std::string tmp = dir + ".tmp" + std::to_string(::getpid());
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  data::DatasetInfo info;
  info.seed = 7;
  info.preset = preset;
  info.settings = {{"logs", logs}, {"duration_s", duration}, {"generator", "tests/engine/train fixture"}};
  CheckerRenderer renderer;
  engine::world::GenerateOptions opt;
  opt.preset = data::sensorPreset(preset);
  opt.world.duration = duration;
  opt.renderer = &renderer;
  std::map<std::string, std::vector<std::string>> tokens;
  for (const char* s : data::kSplitNames) info.splits[s] = {};
  for (int i = 0; i < logs; ++i) {
    const std::string name = "log_" + std::to_string(i);
    info.logs.push_back(name);
    auto sum = engine::world::generateLog(tmp, name, engine::world::logSeed(info.seed, i), opt);
    const std::string split = i + 1 < logs ? "train" : "val";
    info.splits[split].push_back(name);
    tokens[split].insert(tokens[split].end(), sum.sceneTokens.begin(), sum.sceneTokens.end());
  }
  for (const char* s : data::kSplitNames) data::writeSplitFile(tmp, s, tokens[s]);
  data::writeDatasetInfo(tmp, info);
  { std::ofstream(fs::path(tmp) / "ready") << "ok\n"; }
  std::error_code ec;
  fs::rename(tmp, dir, ec);
  if (ec) fs::remove_all(tmp);  // another test process made it first
  return dir;
}

inline std::string tinyDataset() { return generatedDataset("tiny", 3, 9.0); }

}  // namespace td::test
