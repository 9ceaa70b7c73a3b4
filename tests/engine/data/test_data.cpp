// Data tests: format round trip, validating reader errors, the training-safe API, features math.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <type_traits>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/data/dataset.hpp"
#include "engine/data/features.hpp"

using namespace td::engine;
using namespace td::engine::data;
namespace fs = std::filesystem;

namespace {

// Detection idiom: does T have a member named `annotations` / `scene` / `log`?
template <class T, class = void>
struct HasAnnotations : std::false_type {};
template <class T>
struct HasAnnotations<T, std::void_t<decltype(std::declval<T>().annotations)>> : std::true_type {};
template <class T, class = void>
struct HasSceneAccess : std::false_type {};
template <class T>
struct HasSceneAccess<T, std::void_t<decltype(std::declval<T>().scene(0))>> : std::true_type {};
template <class T, class = void>
struct HasLogAccess : std::false_type {};
template <class T>
struct HasLogAccess<T, std::void_t<decltype(std::declval<T>().log(0))>> : std::true_type {};

static_assert(!HasAnnotations<SceneFeatures>::value, "training features must not carry annotations");
static_assert(!HasAnnotations<EgoFrame>::value, "training frames must not carry annotations");
static_assert(!HasSceneAccess<TrainingSet>::value && !HasLogAccess<TrainingSet>::value,
              "TrainingSet must not hand out scenes or logs");
static_assert(HasAnnotations<Frame>::value && HasSceneAccess<EvalSet>::value, "detectors work");

// A 16-frame log (3 scenes) written by hand: ego drives along x at 4 m/s, turning slightly.
struct Fixture {
  std::string dir;
  Log log;
  explicit Fixture(const std::string& name) {
    dir = (fs::temp_directory_path() / ("td_data_" + name + std::to_string(::getpid()))).string();
    fs::remove_all(dir);
    log.name = "log_0000";
    log.mapName = "test";
    log.scenario = "follow";
    const int widths[3] = {34, 60, 34};
    for (size_t c = 0; c < 3; ++c) {
      log.cameras[c].name = kCameraNames[c];
      log.cameras[c].width = widths[c], log.cameras[c].height = 32;
      log.cameras[c].K(0, 0) = log.cameras[c].K(1, 1) = 48.3;
    }
    Lane lane;
    lane.id = 100, lane.roadblock = 1, lane.centerline = {{0, 0}, {100, 0}};
    lane.polygon = {{0, -1.75}, {100, -1.75}, {100, 1.75}, {0, 1.75}};
    log.map.lanes.push_back(lane);
    log.map.drivable.push_back({1, false, lane.polygon});
    for (int i = 0; i < 16; ++i) {
      Frame f;
      char tok[17];
      std::snprintf(tok, sizeof tok, "%016x", 0xabc000 + i);
      f.token = tok;
      f.timestampUs = i * 500000;
      f.ego.pose = Pose2(2.0 * i, 0.1 * i, 0.01 * i);
      f.ego.vx = 4.0 + 0.1 * i, f.ego.vy = 0.3, f.ego.ax = 0.5, f.ego.ay = -0.2;
      f.ego.command = i % 2 ? DrivingCommand::kLeft : DrivingCommand::kForward;
      for (size_t c = 0; c < 3; ++c) f.cameraFiles[c] = std::string("cams/") + kCameraNames[c] + "/" + f.token + ".png";
      f.lidarFile = "lidar/" + f.token + ".bin";
      f.annotations.routeRoadblocks = {1};
      AgentBox a;
      a.track = "car_1", a.pose = Pose2(2.0 * i + 10, 0, 0), a.vx = 4;
      f.annotations.agents.push_back(a);
      log.frames.push_back(f);
      for (size_t c = 0; c < 3; ++c) {
        cv::Mat img(32, widths[c], CV_8UC3, cv::Scalar(10 * static_cast<int>(c), 100, 200));  // BGR
        fs::create_directories(fs::path(dir) / log.name / "cams" / kCameraNames[c]);
        cv::imwrite((fs::path(dir) / log.name / f.cameraFiles[c]).string(), img);
      }
      const float pts[8] = {1.0f, 1.0f, 1.0f, 0.5f, 1.1f, 1.2f, 0.1f, 0.5f};  // second is ground (z < 0.2)
      writeFileAtomic((fs::path(dir) / log.name / f.lidarFile).string(), std::string(reinterpret_cast<const char*>(pts), sizeof pts));
    }
    writeLog(dir, log);
    DatasetInfo info;
    info.seed = 1, info.preset = "tiny", info.logs = {log.name};
    info.splits = {{"train", {log.name}}, {"val", {}}, {"test", {}}};
    writeDatasetInfo(dir, info);
    std::vector<std::string> tokens;
    for (int first : sliceScenes(log)) tokens.push_back(log.frames[static_cast<size_t>(first + 3)].token);
    writeSplitFile(dir, "train", tokens);
    writeSplitFile(dir, "val", {});
    writeSplitFile(dir, "test", {});
  }
  ~Fixture() { fs::remove_all(dir); }
  std::string logFile() const { return logJsonPath(dir, log.name); }
};

std::string expectInputError(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError";
  return "";
}

}  // namespace

TEST(Format, RoundTrip) {
  Fixture fx("rt");
  const auto back = readLog(fx.dir, fx.log.name);
  EXPECT_EQ(logToJson(*back).dump(), logToJson(fx.log).dump());
  ASSERT_EQ(back->frames.size(), 16u);
  EXPECT_EQ(back->frames[5].ego.command, DrivingCommand::kLeft);
  EXPECT_DOUBLE_EQ(back->frames[5].ego.pose.x, 10.0);
  const auto eval = EvalSet::open(fx.dir, "train");
  ASSERT_EQ(eval.size(), 3u);  // 16 - 14 + 1
  EXPECT_EQ(eval.scene(0).token, fx.log.frames[3].token);
  EXPECT_EQ(eval.scene(2).current().annotations.agents.at(0).track, "car_1");
  EXPECT_EQ(readDatasetInfo(fx.dir).preset, "tiny");
}

// Lane speed_limit: written when known, read back, optional for files written before it existed,
// and a non-positive value is refused with the field path.
TEST(Format, LaneSpeedLimitIsOptional) {
  Fixture fx("speed");
  fx.log.map.lanes[0].speedLimit = 12.5;
  writeLog(fx.dir, fx.log);
  nlohmann::json j = nlohmann::json::parse(readFile(fx.logFile()));
  EXPECT_DOUBLE_EQ(j["map"]["lanes"][0]["speed_limit"].get<double>(), 12.5);
  EXPECT_DOUBLE_EQ(readLog(fx.dir, fx.log.name)->map.lanes[0].speedLimit, 12.5);
  j["map"]["lanes"][0].erase("speed_limit");  // an old file
  writeFileAtomic(fx.logFile(), j.dump());
  EXPECT_DOUBLE_EQ(readLog(fx.dir, fx.log.name)->map.lanes[0].speedLimit, 0.0);
  // Unknown (0) is not written at all, so it stays unknown on the way back.
  fx.log.map.lanes[0].speedLimit = 0.0;
  writeLog(fx.dir, fx.log);
  EXPECT_FALSE(nlohmann::json::parse(readFile(fx.logFile()))["map"]["lanes"][0].contains("speed_limit"));
  j["map"]["lanes"][0]["speed_limit"] = -3.0;
  writeFileAtomic(fx.logFile(), j.dump());
  const std::string msg = expectInputError([&] { readLog(fx.dir, fx.log.name); });
  EXPECT_NE(msg.find("map.lanes[0].speed_limit"), std::string::npos) << msg;
  EXPECT_NE(msg.find("positive"), std::string::npos) << msg;
}

TEST(Format, BadInputNamesFileAndField) {
  Fixture fx("bad");
  const std::string good = readFile(fx.logFile());
  auto withLog = [&](const std::string& text) {
    writeFileAtomic(fx.logFile(), text);
    return expectInputError([&] { readLog(fx.dir, fx.log.name); });
  };
  nlohmann::json j = nlohmann::json::parse(good);
  j["frames"][3]["ego"]["vx"] = "fast";
  std::string msg = withLog(j.dump());
  EXPECT_NE(msg.find(fx.logFile()), std::string::npos) << msg;
  EXPECT_NE(msg.find("frames[3].ego.vx"), std::string::npos) << msg;
  j = nlohmann::json::parse(good);
  j["frames"][2].erase("token");
  EXPECT_NE(withLog(j.dump()).find("frames[2].token': missing"), std::string::npos);
  j = nlohmann::json::parse(good);
  j["frames"][4]["ego"]["command"] = "reverse";
  EXPECT_NE(withLog(j.dump()).find("frames[4].ego.command"), std::string::npos);
  j = nlohmann::json::parse(good);
  j["frames"][6]["timestamp_us"] = 0;
  EXPECT_NE(withLog(j.dump()).find("timestamps must increase"), std::string::npos);
  j = nlohmann::json::parse(good);
  j["cameras"][1]["name"] = "CAM_B0";
  EXPECT_NE(withLog(j.dump()).find("cameras[1].name"), std::string::npos);
  j = nlohmann::json::parse(good);
  j["frames"][1]["annotations"]["agents"][0]["type"] = "dragon";
  EXPECT_NE(withLog(j.dump()).find("agents[0].type"), std::string::npos);
  EXPECT_NE(withLog("{ not json").find("invalid JSON"), std::string::npos);
  // dataset.json problems.
  writeFileAtomic(fx.logFile(), good);
  const std::string ds = (fs::path(fx.dir) / "dataset.json").string();
  nlohmann::json d = nlohmann::json::parse(readFile(ds));
  d["splits"]["train"] = {"log_9999"};
  writeFileAtomic(ds, d.dump());
  msg = expectInputError([&] { readDatasetInfo(fx.dir); });
  EXPECT_NE(msg.find("splits.train[0]"), std::string::npos) << msg;
  d["version"] = 99;
  writeFileAtomic(ds, d.dump());
  EXPECT_NE(expectInputError([&] { readDatasetInfo(fx.dir); }).find("unsupported version"), std::string::npos);
  // Split file with a malformed token.
  writeFileAtomic(splitFilePath(fx.dir, "val"), "xyz\n");
  EXPECT_NE(expectInputError([&] { readSplitFile(fx.dir, "val"); }).find("line 1"), std::string::npos);
  fs::remove(ds);
  EXPECT_NE(expectInputError([&] { readDatasetInfo(fx.dir); }).find("missing"), std::string::npos);
}

TEST(Features, TrainingSetReadsNoAnnotations) {
  Fixture fx("train");
  // Break every annotation and the map: the training path must not notice, evaluation must.
  nlohmann::json j = nlohmann::json::parse(readFile(fx.logFile()));
  for (auto& f : j["frames"]) f["annotations"] = "classified";
  j["map"] = 42;
  writeFileAtomic(fx.logFile(), j.dump());
  EXPECT_THROW(EvalSet::open(fx.dir, "train"), InputError);
  const auto ts = TrainingSet::open(fx.dir, "train");
  ASSERT_EQ(ts.size(), 3u);
  const SceneFeatures s = ts.load(1);  // frames 1..14, current = frame 4
  EXPECT_EQ(s.token, fx.log.frames[4].token);
  // Status: command left (frame 4 is even -> forward), vx, vy, ax, ay.
  EXPECT_EQ(s.status[1], 1.0f);
  EXPECT_FLOAT_EQ(s.status[4], 4.4f);
  EXPECT_FLOAT_EQ(s.status[5], 0.3f);
  // Target 0 = frame 5 relative to frame 4: dx = 2, dy = 0.1 in the global frame, rotated by -0.04.
  const double c = std::cos(0.04), sn = std::sin(0.04);
  EXPECT_NEAR(s.target[0].x, c * 2 + sn * 0.1, 1e-9);
  EXPECT_NEAR(s.target[0].y, -sn * 2 + c * 0.1, 1e-9);
  EXPECT_NEAR(s.target[0].heading, 0.01, 1e-12);
  EXPECT_NEAR(s.target[7].heading, 0.08, 1e-12);
  EXPECT_NEAR(s.targetSpeeds[7], std::hypot(4.0 + 1.2, 0.3), 1e-9);
  EXPECT_NEAR(s.history[3].x, 0.0, 1e-12);
  EXPECT_NEAR(s.history[0].heading, -0.03, 1e-12);
  // Camera: tiny preset 128x32, RGB (the PNG was written BGR (10c, 100, 200)).
  EXPECT_EQ(s.camera.width, 128);
  EXPECT_EQ(s.camera.height, 32);
  EXPECT_EQ(s.camera.at(0, 0, 0), 200);
  EXPECT_EQ(s.camera.at(0, 127, 2), 20);
  // LiDAR: tiny = 64 bins over [-32, 32] (1 m): the z = 1 point at (1, 1) -> bin (33, 33) = 1/5;
  // the z = 0.1 point is ground and dropped.
  EXPECT_EQ(s.lidar.bins, 64);
  EXPECT_FLOAT_EQ(s.lidar.at(33, 33), 0.2f);
  double sum = 0;
  for (float v : s.lidar.data) sum += v;
  EXPECT_FLOAT_EQ(sum, 0.2f);
}

TEST(Features, CorruptSensorMakesOnlyThatSceneUnusable) {
  Fixture fx("corrupt");
  // Scene 0's current frame is frame 3: truncate its lidar file; scene 1's camera gets garbage.
  const auto f3 = fs::path(fx.dir) / fx.log.name / fx.log.frames[3].lidarFile;
  writeFileAtomic(f3.string(), "abc");
  const auto ts = TrainingSet::open(fx.dir, "train");
  EXPECT_EQ(ts.size(), 2u);
  EXPECT_EQ(ts.droppedScenes(), 1u);
  EXPECT_EQ(ts.token(0), fx.log.frames[4].token);
  const auto cam = fs::path(fx.dir) / fx.log.name / fx.log.frames[4].cameraFiles[1];
  writeFileAtomic(cam.string(), std::string("\xFF\xD8 this is not really a jpeg"));
  EXPECT_FALSE(ts.tryLoad(0).has_value());
  const std::string msg = expectInputError([&] { ts.load(0); });
  EXPECT_NE(msg.find(cam.string()), std::string::npos) << msg;
  EXPECT_TRUE(ts.tryLoad(1).has_value());
  EXPECT_THROW(TrainingSet::open(fx.dir, "nope"), UsageError);
}

TEST(Features, HistogramFollowsNavsim) {
  const auto p = sensorPreset("paper");  // 256 bins, 0.25 m
  std::vector<float> pts;
  auto add = [&](float x, float y, float z, int n = 1) {
    for (int i = 0; i < n; ++i) pts.insert(pts.end(), {x, y, z, 0.f});
  };
  add(0.1f, -0.1f, 1.0f, 7);   // 7 hits -> clipped at 5 -> 1.0, bin x = 128, y = 127
  add(10.0f, 5.0f, 0.5f, 2);   // bin (168, 148): 2/5
  add(10.0f, 5.0f, 0.2f);      // z = 0.2 is not > 0.2: dropped
  add(10.0f, 5.0f, 150.0f);    // above 100 m: dropped
  add(32.0f, -32.0f, 1.0f);    // right edge is inside the last bin (numpy histogramdd), left edge bin 0
  add(32.5f, 0.0f, 1.0f);      // outside
  const auto bev = lidarHistogram(pts, p);
  EXPECT_FLOAT_EQ(bev.at(128, 127), 1.0f);
  EXPECT_FLOAT_EQ(bev.at(168, 148), 0.4f);
  EXPECT_FLOAT_EQ(bev.at(255, 0), 0.2f);
  double sum = 0;
  for (float v : bev.data) sum += v;
  EXPECT_FLOAT_EQ(sum, 1.6f);
}

TEST(Features, StitchAppliesTransfuserCropToRawImages) {
  std::array<CameraTensor, 3> imgs;
  std::array<CameraCalibration, 3> cal;
  for (size_t c = 0; c < 3; ++c) {
    imgs[c].width = 1920, imgs[c].height = 1080;
    imgs[c].rgb.assign(1920 * 1080 * 3, 0);
    cal[c].layout = "raw";
  }
  // Mark pixel (row 28, col 416) of L0 (the crop's top-left) and (row 1051, col 1919) of F0.
  imgs[0].rgb[(28 * 1920 + 416) * 3] = 255;
  imgs[1].rgb[(1051 * 1920 + 1919) * 3 + 1] = 255;
  SensorPreset full = sensorPreset("paper");
  full.cameraWidth = 4096, full.cameraHeight = 1024;  // no resize: check the crop exactly
  const auto s = stitchCameras(imgs, cal, full);
  EXPECT_EQ(s.width, 4096);
  EXPECT_EQ(s.height, 1024);
  EXPECT_EQ(s.at(0, 0, 0), 255);
  EXPECT_EQ(s.at(1023, 1088 + 1919, 1), 255);
  int lit = 0;
  for (uint8_t v : s.rgb) lit += v > 0;
  EXPECT_EQ(lit, 2);
  EXPECT_EQ(stitchCameras(imgs, cal, sensorPreset("paper")).width, 1024);
}

TEST(Features, PresetsMatchTheModelSizes) {
  EXPECT_EQ(sensorPreset("paper").lidarBins, 256);
  EXPECT_DOUBLE_EQ(sensorPreset("paper").metersPerBin(), 0.25);
  EXPECT_EQ(sensorPreset("small").cameraWidth, 512);
  EXPECT_DOUBLE_EQ(sensorPreset("small").metersPerBin(), 0.5);
  EXPECT_EQ(sensorPreset("tiny").cameraHeight, 32);
  EXPECT_THROW(sensorPreset("huge"), UsageError);
}
