// One log on disk: simulation -> cameras (renderer) + LiDAR -> JPEG / float32 files -> log.json.
#include "engine/world/log_generator.hpp"

#include <cmath>
#include <cstring>
#include <set>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/data/dataset.hpp"
#include "engine/world/sensors.hpp"

namespace td::engine::world {
namespace fs = std::filesystem;

uint64_t logSeed(uint64_t datasetSeed, int index) {
  uint64_t z = datasetSeed * 0x9E3779B97F4A7C15ULL + static_cast<uint64_t>(index) * 0xD1B54A32D192ED03ULL + 1;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::vector<std::string> sceneTags(const data::Log& log, int first) {
  using data::DrivingCommand;
  std::vector<std::string> tags;
  const auto& cur = log.frames[static_cast<size_t>(first + data::kCurrentFrame)];
  const auto& last = log.frames[static_cast<size_t>(first + data::kCurrentFrame + data::kTargetPoses)];
  const Pose2 end = cur.ego.pose.relative(last.ego.pose);
  if (cur.ego.command == DrivingCommand::kLeft) tags.push_back("turn_left");
  if (cur.ego.command == DrivingCommand::kRight) tags.push_back("turn_right");
  const double v0 = std::hypot(cur.ego.vx, cur.ego.vy), v1 = std::hypot(last.ego.vx, last.ego.vy);
  if (v0 < 0.5) tags.push_back("stationary");
  else if (v1 < 0.5) tags.push_back("stop");
  if (cur.ego.command == DrivingCommand::kForward && std::abs(end.heading) > 0.35) tags.push_back("curve");
  if (cur.ego.command == DrivingCommand::kForward && std::abs(end.y) > 2.0 && std::abs(end.heading) < 0.2)
    tags.push_back("lane_change");
  bool lead = false, ped = false;
  for (const auto& a : cur.annotations.agents) {
    const Eigen::Vector2d p = cur.ego.pose.applyInverse(a.pose.position());
    if (p.x() < 0 || p.x() > 40) continue;
    if (a.type == data::AgentType::kPedestrian && std::abs(p.y()) < 8) ped = true;
    if (a.type == data::AgentType::kVehicle && std::abs(p.y()) < 1.8) lead = true;
  }
  if (lead) tags.push_back("lead_vehicle");
  // A red light on a connector of the ego's route ahead (forward lanes: id % 100 < 50).
  const std::set<int> route(cur.annotations.routeRoadblocks.begin(), cur.annotations.routeRoadblocks.end());
  for (const auto& t : cur.annotations.trafficLights)
    if (t.status == data::TrafficLightStatus::kRed && t.laneConnector % 100 < 50 && route.count(t.laneConnector / 100)) {
      tags.push_back("red_light");
      break;
    }
  if (ped) tags.push_back("pedestrian_ahead");
  if (tags.empty()) tags.push_back("cruise");
  return tags;
}

LogSummary summarizeLog(const data::Log& log) {
  LogSummary s;
  s.name = log.name, s.scenario = log.scenario, s.frames = static_cast<int>(log.frames.size());
  for (int first : data::sliceScenes(log)) {
    s.sceneTokens.push_back(log.frames[static_cast<size_t>(first + data::kCurrentFrame)].token);
    for (const auto& t : sceneTags(log, first)) ++s.sceneTags[t];
  }
  return s;
}

LogSummary generateLog(const std::string& dir, const std::string& name, uint64_t seed, const GenerateOptions& opt) {
  if (!opt.renderer) throw Error("generateLog: no camera renderer was injected");
  Rng pick(seed ^ 0x5CE7A710ULL);
  const Scenario scenario = drawScenario(pick);
  SimulatedLog sim = simulateLog(opt.world, scenario, seed, name);
  data::Log& log = sim.log;
  const auto cams = presetCameras(opt.preset);
  for (size_t c = 0; c < data::kNumCameras; ++c) log.cameras[c] = calibrationOf(cams[c], "transfuser_crop");
  log.lidarToEgo = Eigen::Matrix4d::Identity();
  const LidarConfig lidar = LidarConfig::fromPreset(opt.preset);
  const fs::path folder = fs::path(dir) / name;
  const std::vector<int> params = {cv::IMWRITE_JPEG_QUALITY, opt.jpegQuality};
  for (size_t i = 0; i < log.frames.size(); ++i) {
    auto& f = log.frames[i];
    const WorldSnapshot snap = sim.snapshot(i);
    for (size_t c = 0; c < data::kNumCameras; ++c) {
      const CameraImage img = opt.renderer->render(snap, f.ego.pose, cams[c]);
      if (img.width != cams[c].width || img.height != cams[c].height)
        throw Error("camera renderer returned " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                    " for " + cams[c].name);
      cv::Mat rgb(img.height, img.width, CV_8UC3, const_cast<uint8_t*>(img.rgb.data())), bgr;
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      std::vector<uint8_t> jpg;
      cv::imencode(".jpg", bgr, jpg, params);
      f.cameraFiles[c] = std::string("cams/") + data::kCameraNames[c] + "/" + f.token + ".jpg";
      writeFileAtomic((folder / f.cameraFiles[c]).string(), std::string(jpg.begin(), jpg.end()));
    }
    const std::vector<float> pts = castLidar(snap, f.ego.pose, lidar);
    std::string bytes(pts.size() * sizeof(float), '\0');
    std::memcpy(bytes.data(), pts.data(), bytes.size());
    f.lidarFile = "lidar/" + f.token + ".bin";
    writeFileAtomic((folder / f.lidarFile).string(), bytes);
    if (opt.onFrame) opt.onFrame(static_cast<int>(i) + 1);
  }
  // log.json last: its presence marks the log finished (resume relies on it).
  data::writeLog(dir, log);
  LogSummary s = summarizeLog(log);
  s.laneChanges = sim.laneChanges;
  return s;
}

}  // namespace td::engine::world
