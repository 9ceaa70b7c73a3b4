// NAVSIM importer end to end: an OpenScene-layout fixture -> scripts/navsim_import.py -> our C++
// readers. The fixture's values follow the closed-form rules in make_openscene_fixture.py's
// docstring; every expectation here is re-derived from those rules by hand, not read back from the
// fixture.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/data/dataset.hpp"
#include "engine/data/features.hpp"
#include "engine/data/pcd.hpp"
#include "engine/eval/from_scene.hpp"
#include "engine/eval/pdm_score.hpp"

using namespace td::engine;
using namespace td::engine::data;
namespace fs = std::filesystem;

namespace {

const char* const kLogNames[3] = {"2021.06.01.10.00.00_veh-01_00001_00100",
                                  "2021.06.01.11.00.00_veh-02_00001_00100",
                                  "2021.06.02.09.00.00_veh-03_00001_00100"};
const double kYaw0[3] = {0.3, 3.0, -1.2};

std::string python() {
  if (const char* env = std::getenv("TD_IMPORT_PYTHON"); env && *env) return env;
  return TD_IMPORT_PYTHON;
}

struct RunResult {
  int rc = -1;
  std::string output;
};

RunResult run(const std::string& cmd, const std::string& logFile) {
  const int status = std::system((cmd + " > '" + logFile + "' 2>&1").c_str());
  RunResult r;
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.output = readFile(logFile);
  return r;
}

std::string q(const std::string& s) {
  return "'" + s + "'";
}

std::string tokenOf(int log, int k) {
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%02x%014x", 0xa0 + log, k);
  return buf;
}

// Fixture rules (make_openscene_fixture.py).
Pose2 egoPose(int log, int k) {
  return Pose2(664000.0 + 100 * log + 4 * k, 3997000.0 + 0.25 * k * k,
               wrapAngle(kYaw0[log] + 0.05 * k));
}
DrivingCommand commandOf(int k) {
  const DrivingCommand c[5] = {DrivingCommand::kLeft, DrivingCommand::kForward,
                               DrivingCommand::kRight, DrivingCommand::kUnknown,
                               DrivingCommand::kUnknown};
  return c[k % 5];
}

struct Imported {
  std::string root, fixture, out, out2, maps, out3;
  RunResult importRun, importRun2, importRun3;
};

Imported& imported() {
  static Imported* s = [] {
    auto* im = new Imported;
    im->root =
        (fs::temp_directory_path() / ("td_navsim_import_" + std::to_string(::getpid()))).string();
    fs::remove_all(im->root);
    fs::create_directories(im->root);
    im->fixture = im->root + "/openscene";
    im->out = im->root + "/ds";
    im->out2 = im->root + "/ds2";
    im->maps = im->root + "/nuplan-maps";
    im->out3 = im->root + "/ds_mapped";
    // Three solid 1920x1080 JPEGs (BGR): CAM_L0 red, CAM_F0 green, CAM_R0 blue.
    const cv::Scalar colors[3] = {{30, 30, 220}, {30, 220, 30}, {220, 30, 30}};
    std::string jpegs;
    for (int c = 0; c < 3; ++c) {
      const std::string p = im->root + "/cam" + std::to_string(c) + ".jpg";
      cv::imwrite(p, cv::Mat(1080, 1920, CV_8UC3, colors[c]));
      jpegs += " " + q(p);
    }
    const RunResult fx =
        run(python() + " " +
                q(std::string(TD_SOURCE_DIR) + "/tests/scripts/make_openscene_fixture.py") + " " +
                q(im->fixture) + jpegs + " " + q(im->maps),
            im->root + "/fixture.log");
    if (fx.rc != 0) ADD_FAILURE() << "fixture script failed:\n" << fx.output;
    const std::string importer =
        python() + " " + q(std::string(TD_SOURCE_DIR) + "/scripts/navsim_import.py");
    const std::string args =
        " --root " + q(im->fixture) + " --split mini --split test --val-fraction 0.5 --out ";
    im->importRun = run(importer + args + q(im->out), im->root + "/import.log");
    im->importRun2 = run(importer + args + q(im->out2), im->root + "/import2.log");
    im->importRun3 = run(importer + " --root " + q(im->fixture) + " --split mapped:test --maps " +
                             q(im->maps) + " --out " + q(im->out3),
                         im->root + "/import3.log");
    return im;
  }();
  return *s;
}

// Removes the temp folder after all tests (TD_KEEP_TMP=1 keeps it for inspection).
class CleanupTmp : public ::testing::Environment {
 public:
  void TearDown() override {
    const char* keep = std::getenv("TD_KEEP_TMP");
    if (!(keep && *keep == '1'))
      fs::remove_all(fs::temp_directory_path() /
                     ("td_navsim_import_" + std::to_string(::getpid())));
  }
};
::testing::Environment* const kCleanup = ::testing::AddGlobalTestEnvironment(new CleanupTmp);

class NavsimImport : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(imported().importRun.rc, 0) << imported().importRun.output; }
  const std::string& out() { return imported().out; }
};

}  // namespace

TEST_F(NavsimImport, DatasetSplitsAndScenes) {
  const DatasetInfo info = readDatasetInfo(out());
  EXPECT_EQ(info.preset, "paper");
  EXPECT_EQ(info.settings.value("has_map", true), false);
  EXPECT_EQ(info.splits.at("train"), std::vector<std::string>{kLogNames[0]});
  EXPECT_EQ(info.splits.at("val"),
            std::vector<std::string>{kLogNames[1]});  // --val-fraction 0.5 of mini
  EXPECT_EQ(info.splits.at("test"),
            std::vector<std::string>{kLogNames[2]});  // "test" split -> test
  // Log 0: 16 frames -> windows with current frame 3, 4, 5; frame 5 has no route (NAVSIM
  // has_route).
  EXPECT_EQ(readSplitFile(out(), "train"),
            (std::vector<std::string>{tokenOf(0, 3), tokenOf(0, 4)}));
  EXPECT_EQ(readSplitFile(out(), "val"), (std::vector<std::string>{tokenOf(1, 3), tokenOf(1, 4)}));
  EXPECT_EQ(readSplitFile(out(), "test"), (std::vector<std::string>{tokenOf(2, 3)}));
  const EvalSet all = EvalSet::open(out(), "all");
  EXPECT_EQ(all.size(), 5u);
  EXPECT_EQ(all.info().scenarioMix["train"]["scenes"].get<int>(), 2);
  // The summary names what was skipped or missing.
  const std::string& o = imported().importRun.output;
  EXPECT_NE(o.find("unknown object type x45"), std::string::npos)
      << o;  // one "animal" per frame, 45 frames
  EXPECT_NE(o.find("missing camera x1"), std::string::npos) << o;
  EXPECT_NE(o.find("missing lidar x1"), std::string::npos) << o;
  EXPECT_NE(o.find("non-finite velocity x3"), std::string::npos) << o;
}

TEST_F(NavsimImport, EgoPosesCommandsAndTimestamps) {
  for (int log = 0; log < 3; ++log) {
    const auto l = readLog(out(), kLogNames[log]);
    EXPECT_EQ(l->mapName, "us-nv-las-vegas-strip");
    EXPECT_EQ(l->scenario, "");
    ASSERT_EQ(l->frames.size(), static_cast<size_t>(16 - log));
    for (int k = 0; k < static_cast<int>(l->frames.size()); ++k) {
      const Frame& f = l->frames[static_cast<size_t>(k)];
      const Pose2 want = egoPose(log, k);
      EXPECT_EQ(f.token, tokenOf(log, k));
      EXPECT_EQ(f.timestampUs, 1622541600000000LL + log * 1000000000LL + 500000LL * k);
      EXPECT_NEAR(f.ego.pose.x, want.x, 1e-4);
      EXPECT_NEAR(f.ego.pose.y, want.y, 1e-4);
      // k = 2 stores the negated quaternion: the same yaw must come out.
      EXPECT_NEAR(wrapAngle(f.ego.pose.heading - want.heading), 0.0, 1e-4) << log << " " << k;
      EXPECT_NEAR(f.ego.vx, 4 + 0.1 * k, 1e-4);
      EXPECT_NEAR(f.ego.vy, 0.01 * k, 1e-4);
      EXPECT_NEAR(f.ego.ax, 0.2, 1e-4);
      EXPECT_NEAR(f.ego.ay, -0.1, 1e-4);
      EXPECT_EQ(f.ego.command, commandOf(k)) << log << " " << k;
      if (log == 0 && k == 5)
        EXPECT_TRUE(f.annotations.routeRoadblocks.empty());
      else if (log == 2)  // a non-integer roadblock id gets a stable fallback id
        EXPECT_EQ(f.annotations.routeRoadblocks, std::vector<int>{1 << 30});
      else
        EXPECT_EQ(f.annotations.routeRoadblocks, (std::vector<int>{1000, 1001}));
    }
  }
}

TEST_F(NavsimImport, TargetIsEightPosesRelativeToCurrentRearAxle) {
  const TrainingSet train = TrainingSet::open(out(), "train");
  ASSERT_EQ(train.size(), 2u);
  for (size_t s = 0; s < 2; ++s) {
    const SceneFeatures f = train.load(s);
    const int cur = 3 + static_cast<int>(s);  // scene s of log 0 has current frame 3 + s
    EXPECT_EQ(f.token, tokenOf(0, cur));
    const Pose2 c = egoPose(0, cur);
    for (int k = 0; k < kTargetPoses; ++k) {
      // Hand-written SE(2) inverse: translate by -c, rotate by -heading (x forward, y left).
      const Pose2 p = egoPose(0, cur + 1 + k);
      const double dx = p.x - c.x, dy = p.y - c.y;
      const double wx = std::cos(c.heading) * dx + std::sin(c.heading) * dy;
      const double wy = -std::sin(c.heading) * dx + std::cos(c.heading) * dy;
      EXPECT_NEAR(f.target[static_cast<size_t>(k)].x, wx, 2e-4) << k;
      EXPECT_NEAR(f.target[static_cast<size_t>(k)].y, wy, 2e-4) << k;
      EXPECT_NEAR(f.target[static_cast<size_t>(k)].heading, 0.05 * (k + 1), 2e-4) << k;
      EXPECT_NEAR(f.targetSpeeds[static_cast<size_t>(k)],
                  std::hypot(4 + 0.1 * (cur + 1 + k), 0.01 * (cur + 1 + k)), 2e-4);
    }
    EXPECT_NEAR(f.history[0].x,
                -(4 * 3 * std::cos(c.heading) +
                  (0.25 * (cur * cur - (cur - 3) * (cur - 3))) * std::sin(c.heading)),
                2e-4);
    // Status: command one-hot (left, forward, right, unknown), vx, vy, ax, ay.
    StatusFeature want{};
    want[static_cast<size_t>(commandOf(cur))] = 1.0f;
    want[4] = static_cast<float>(4 + 0.1 * cur), want[5] = static_cast<float>(0.01 * cur),
    want[6] = 0.2f, want[7] = -0.1f;
    for (int i = 0; i < 8; ++i)
      EXPECT_NEAR(f.status[static_cast<size_t>(i)], want[static_cast<size_t>(i)], 1e-4) << i;
  }
  // Log 1's heading crosses +pi (3.0 + 0.05 k): the target heading must still be the small
  // increment.
  const TrainingSet val = TrainingSet::open(out(), "val");
  ASSERT_EQ(val.size(), 1u);  // scene a1..04 lost its CAM_L0 at the current frame
  EXPECT_EQ(val.droppedScenes(), 1u);
  const SceneFeatures v = val.load(0);
  EXPECT_EQ(v.token, tokenOf(1, 3));
  for (int k = 0; k < kTargetPoses; ++k)
    EXPECT_NEAR(v.target[static_cast<size_t>(k)].heading, 0.05 * (k + 1), 2e-4);
  // EvalSet keeps it (annotations do not need the camera).
  EXPECT_EQ(EvalSet::open(out(), "val").size(), 2u);
}

TEST_F(NavsimImport, CameraCalibrationAndImages) {
  const auto l = readLog(out(), kLogNames[0]);
  const double c55 = std::cos(55 * kPi / 180), s55 = std::sin(55 * kPi / 180);
  // cam_to_ego = lidar2ego * sensor2lidar must give back the mounting the fixture chose:
  // optical axis (camera z) along ego +x yawed by +-55 deg, camera x to the right, camera y down.
  const Eigen::Matrix3d rF = (Eigen::Matrix3d() << 0, 0, 1, -1, 0, 0, 0, -1, 0).finished();
  const Eigen::Matrix3d rz55 = (Eigen::Matrix3d() << c55, -s55, 0, s55, c55, 0, 0, 0, 1).finished();
  const Eigen::Matrix3d rzm55 =
      (Eigen::Matrix3d() << c55, s55, 0, -s55, c55, 0, 0, 0, 1).finished();
  const Eigen::Matrix3d wantR[3] = {rz55 * rF, rF, rzm55 * rF};
  const Eigen::Vector3d wantT[3] = {{1.5, 0.3, 1.55}, {1.6, 0.0, 1.55}, {1.5, -0.3, 1.55}};
  for (size_t c = 0; c < 3; ++c) {
    const CameraCalibration& cal = l->cameras[c];
    EXPECT_EQ(cal.name, kCameraNames[c]);
    EXPECT_EQ(cal.layout, "raw");
    EXPECT_EQ(cal.width, 1920);  // read from the JPEG header
    EXPECT_EQ(cal.height, 1080);
    EXPECT_NEAR(cal.K(0, 0), 1545, 1e-9);
    EXPECT_NEAR(cal.K(1, 1), 1545, 1e-9);
    EXPECT_NEAR(cal.K(0, 2), 960, 1e-9);
    EXPECT_NEAR(cal.K(1, 2), 560, 1e-9);
    EXPECT_NEAR((cal.camToEgo.topLeftCorner<3, 3>() - wantR[c]).cwiseAbs().maxCoeff(), 0.0, 1e-7)
        << c;
    EXPECT_NEAR((cal.camToEgo.topRightCorner<3, 1>() - wantT[c]).cwiseAbs().maxCoeff(), 0.0, 1e-7)
        << c;
  }
  // lidar2ego: yaw +90 deg, translation (1, 0, 1.8).
  Eigen::Matrix4d wantL;
  wantL << 0, -1, 0, 1, 1, 0, 0, 0, 0, 0, 1, 1.8, 0, 0, 0, 1;
  EXPECT_NEAR((l->lidarToEgo - wantL).cwiseAbs().maxCoeff(), 0.0, 1e-7);
  // The stitched Transfuser input (raw crop, then resize to 1024x256): L0 red | F0 green | R0 blue.
  const SceneFeatures f = TrainingSet::open(out(), "train").load(0);
  ASSERT_EQ(f.camera.width, 1024);
  ASSERT_EQ(f.camera.height, 256);
  // Crop widths 1088 | 1920 | 1088 of 4096 -> 272 | 480 | 272 px at 1024.
  const int cols[3] = {136, 512, 888};
  for (int c = 0; c < 3; ++c)
    for (int ch = 0; ch < 3; ++ch) {
      const int v = f.camera.at(128, cols[c], ch);
      if (ch == c)
        EXPECT_GT(v, 180) << c << " " << ch;
      else
        EXPECT_LT(v, 80) << c << " " << ch;
    }
}

TEST_F(NavsimImport, AnnotationsBecomeGlobalAgentBoxes) {
  const auto l = readLog(out(), kLogNames[1]);  // heading near +-pi: wrap matters
  for (int k : {0, 3, 7}) {
    const Frame& f = l->frames[static_cast<size_t>(k)];
    ASSERT_EQ(f.annotations.agents.size(), 3u);  // the "animal" is skipped
    const Pose2 e = egoPose(1, k);
    const double c = std::cos(e.heading), s = std::sin(e.heading);
    struct Want {
      const char* track;
      AgentType type;
      double x, y, yaw, l, w, h, vx, vy;
    };
    const Want want[3] = {{"veh_1", AgentType::kVehicle, 10, 2, 0.1, 4.5, 1.9, 1.6, 3, 0.5},
                          {"ped_1", AgentType::kPedestrian, 5, -3, -0.5, 0.6, 0.7, 1.8,
                           k == 3 ? 0.0 : 0.2, k == 3 ? 0.0 : 1.0},  // NaN velocity -> 0
                          {"cone_1", AgentType::kTrafficCone, 8, 0, 0.0, 0.4, 0.4, 0.7, 0, 0}};
    for (size_t i = 0; i < 3; ++i) {
      const AgentBox& a = f.annotations.agents[i];
      const Want& w = want[i];
      EXPECT_EQ(a.track, w.track);
      EXPECT_EQ(a.type, w.type);
      EXPECT_NEAR(a.pose.x, e.x + c * w.x - s * w.y, 2e-4) << k << " " << i;
      EXPECT_NEAR(a.pose.y, e.y + s * w.x + c * w.y, 2e-4) << k << " " << i;
      EXPECT_NEAR(wrapAngle(a.pose.heading - (e.heading + w.yaw)), 0.0, 2e-4) << k << " " << i;
      EXPECT_GE(a.pose.heading, -kPi - 1e-9);
      EXPECT_LE(a.pose.heading, kPi + 1e-9);
      EXPECT_NEAR(a.length, w.l, 1e-9);
      EXPECT_NEAR(a.width, w.w, 1e-9);
      EXPECT_NEAR(a.height, w.h, 1e-9);
      EXPECT_NEAR(a.vx, c * w.vx - s * w.vy, 2e-4);
      EXPECT_NEAR(a.vy, s * w.vx + c * w.vy, 2e-4);
    }
  }
  EXPECT_TRUE(l->map.lanes.empty() && l->map.drivable.empty() && l->map.curbs.empty());
}

TEST_F(NavsimImport, LidarPointsMatchTheCppPcdReader) {
  for (int log = 0; log < 3; ++log) {
    const auto l = readLog(out(), kLogNames[log]);
    const std::string split = log == 2 ? "test" : "mini";
    for (int k = 0; k < static_cast<int>(l->frames.size()); ++k) {
      const Frame& f = l->frames[static_cast<size_t>(k)];
      const std::string bin = l->folder + "/" + f.lidarFile;
      if (log == 2 && k == 13) {  // no PCD in the fixture: no .bin, the frame is still there
        EXPECT_FALSE(fs::exists(bin));
        continue;
      }
      const std::vector<float> pts = readLidarBin(bin);
      ASSERT_EQ(pts.size(), static_cast<size_t>(4 * (50 + k - 1)))
          << log << " " << k;  // point 1 is NaN
      // Point j = (0.5 j - 10 + L, j % 7 - 3, 0.1 (j % 5) + 0.05, 3 j % 256); kept index 1 is
      // point 2.
      EXPECT_FLOAT_EQ(pts[0], -10.0f + log);
      EXPECT_FLOAT_EQ(pts[4], 0.5f * 2 - 10 + log);
      EXPECT_FLOAT_EQ(pts[5], -1.0f);
      EXPECT_FLOAT_EQ(pts[6], static_cast<float>(0.1 * 2 + 0.05));
      EXPECT_FLOAT_EQ(pts[7], 6.0f);
      const std::string pcd = imported().fixture + "/sensor_blobs/" + split + "/" + kLogNames[log] +
                              "/MergedPointCloud/" + tokenOf(log, k) + ".pcd";
      const PcdPoints cpp = readPcd(pcd);
      EXPECT_EQ(cpp.header.encoding,
                log == 0 && k == 4 ? PcdEncoding::kAscii : PcdEncoding::kBinary);
      EXPECT_EQ(cpp.droppedNonFinite, 1u);
      EXPECT_EQ(cpp.xyzi, pts) << "python and C++ PCD readers disagree on " << pcd;
    }
  }
  // The BEV histogram sees the points above 0.2 m: z = 0.25, 0.35, 0.45 (j % 5 = 2, 3, 4).
  const SceneFeatures f = TrainingSet::open(out(), "train").load(0);
  double sum = 0;
  for (float v : f.lidar.data) sum += v;
  EXPECT_GT(sum, 0.0);
}

TEST_F(NavsimImport, SameInputSameBytes) {
  ASSERT_EQ(imported().importRun2.rc, 0) << imported().importRun2.output;
  for (const char* name : kLogNames)
    EXPECT_EQ(readFile(logJsonPath(out(), name)), readFile(logJsonPath(imported().out2, name)))
        << name;
  EXPECT_EQ(readFile(out() + "/dataset.json"), readFile(imported().out2 + "/dataset.json"));
  EXPECT_EQ(readFile(out() + "/splits/train.txt"), readFile(imported().out2 + "/splits/train.txt"));
}

TEST_F(NavsimImport, BadInputAndUsage) {
  const std::string root = imported().root;
  const std::string importer =
      python() + " " + q(std::string(TD_SOURCE_DIR) + "/scripts/navsim_import.py");
  auto expect = [&](const std::string& args, int rc, const std::string& part) {
    const RunResult r = run(importer + " " + args, root + "/bad.log");
    EXPECT_EQ(r.rc, rc) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(part), std::string::npos) << args << "\n"
                                                      << r.output << "\nwanted: " << part;
  };
  expect("--root " + q(root) + " --out " + q(root + "/x"), 2, "--split");  // missing --split
  expect("--root " + q(imported().fixture) + " --split mini:dev --out " + q(root + "/x"), 2,
         "NAME[:train|val|test]");
  expect("--root " + q(imported().fixture) + " --split trainval --out " + q(root + "/x"), 1,
         "navsim_logs/trainval: missing");

  // A corrupt pickle and a frame without its ego pose: the error names the file and the field.
  const std::string bad = root + "/badroot";
  fs::create_directories(bad + "/navsim_logs/mini");
  fs::create_directories(bad + "/sensor_blobs/mini");
  writeFileAtomic(bad + "/navsim_logs/mini/broken.pkl", "not a pickle");
  expect("--root " + q(bad) + " --split mini --out " + q(root + "/y"), 1,
         "broken.pkl: not a readable pickle");
  fs::remove(bad + "/navsim_logs/mini/broken.pkl");
  const std::string edit =
      "import pickle,sys; f=pickle.load(open(sys.argv[1],\"rb\")); del "
      "f[2][\"ego2global_translation\"]; "
      "pickle.dump(f,open(sys.argv[2],\"wb\"))";
  const std::string src = imported().fixture + "/navsim_logs/mini/" + kLogNames[0] + ".pkl";
  const std::string dst = bad + "/navsim_logs/mini/" + kLogNames[0] + ".pkl";
  ASSERT_EQ(run(python() + " -c " + q(edit) + " " + q(src) + " " + q(dst), root + "/edit.log").rc,
            0);
  expect("--root " + q(bad) + " --split mini --out " + q(root + "/y"), 1,
         kLogNames[0] + std::string(".pkl: field 'frames[2].ego2global_translation': missing"));
  const std::string edit2 =
      "import pickle,sys; f=pickle.load(open(sys.argv[1],\"rb\")); "
      "f[5][\"anns\"][\"gt_names\"]=f[5][\"anns\"][\"gt_names\"][:2]; "
      "pickle.dump(f,open(sys.argv[2],\"wb\"))";
  ASSERT_EQ(run(python() + " -c " + q(edit2) + " " + q(src) + " " + q(dst), root + "/edit.log").rc,
            0);
  expect("--root " + q(bad) + " --split mini --out " + q(root + "/y"), 1,
         "field 'frames[5].anns.gt_names': 2 entries for 4 gt_boxes");

  // Without numpy (site-packages off) the importer says so instead of a traceback.
  if (run(python() + " -S -c 'import numpy'", root + "/np.log").rc != 0) {
    const RunResult r = run(
        python() + " -S " + q(std::string(TD_SOURCE_DIR) + "/scripts/navsim_import.py") + " --help",
        root + "/np.log");
    EXPECT_EQ(r.rc, 1) << r.output;
    EXPECT_NE(r.output.find("numpy is missing"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("/usr/bin/python3"), std::string::npos) << r.output;
  } else {
    GTEST_SKIP() << "numpy importable without site-packages; cannot test the missing-numpy message";
  }
}

TEST_F(NavsimImport, MaplessScenesAreRefusedByTheEvaluator) {
  // docs/data-format.md "What is missing: the map": no lanes -> no PDM route centreline -> the
  // metric cache refuses the scene with an InputError naming its token. If this changes, update the
  // doc.
  const EvalSet all = EvalSet::open(out(), "all");
  ASSERT_GT(all.size(), 0u);
  for (size_t i = 0; i < all.size(); ++i) {
    const Scene& sc = all.scene(i);
    try {
      eval::buildMetricCache(eval::pdmSceneFromScene(sc));
      ADD_FAILURE() << sc.token << ": a map-less scene was accepted for scoring";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(sc.token + ": route centreline"), std::string::npos)
          << e.what();
    }
  }
}

TEST_F(NavsimImport, ResumeKeepsFinishedLogsAndRedoesOthers) {
  const std::string root = imported().root, ds3 = root + "/ds3";
  fs::remove_all(ds3);
  fs::copy(out(), ds3, fs::copy_options::recursive);
  // Log 1 lost its log.json (an interrupted run): it is redone. Log 0's log.json is replaced by a
  // marked copy (scenario "kept") that still parses: it must stay as is, so --resume did not redo
  // it.
  fs::remove(logJsonPath(ds3, kLogNames[1]));
  fs::remove_all(fs::path(ds3) / kLogNames[1] / "lidar");
  std::string kept = readFile(logJsonPath(ds3, kLogNames[0]));
  const std::string from = "\"scenario\":\"\"";
  ASSERT_NE(kept.find(from), std::string::npos);
  kept.replace(kept.find(from), from.size(), "\"scenario\":\"kept\"");
  writeFileAtomic(logJsonPath(ds3, kLogNames[0]), kept);
  const std::string importer =
      python() + " " + q(std::string(TD_SOURCE_DIR) + "/scripts/navsim_import.py");
  const RunResult r =
      run(importer + " --root " + q(imported().fixture) +
              " --split mini --split test --val-fraction 0.5 --resume --out " + q(ds3),
          root + "/resume.log");
  ASSERT_EQ(r.rc, 0) << r.output;
  EXPECT_EQ(readFile(logJsonPath(ds3, kLogNames[0])), kept);
  EXPECT_EQ(readFile(logJsonPath(ds3, kLogNames[1])), readFile(logJsonPath(out(), kLogNames[1])));
  EXPECT_EQ(readFile(ds3 + "/dataset.json"), readFile(out() + "/dataset.json"));
  EXPECT_EQ(readLidarBin(ds3 + "/" + kLogNames[1] + "/lidar/" + tokenOf(1, 3) + ".bin").size(),
            4u * 52u);
  EXPECT_EQ(TrainingSet::open(ds3, "all").size(), 4u);
  EXPECT_EQ(readLog(ds3, kLogNames[0])->scenario, "kept");
}

// ---- --maps: nuPlan GeoPackage maps (make_openscene_fixture.py MAPPED)
// ----------------------------

namespace {
constexpr double kX0 = 664400.0, kY0 = 3997400.0;
const char* const kMappedLogs[2] = {"2021.06.03.12.00.00_veh-03_00001_00100",
                                    "2021.06.03.12.00.00_veh-04_00001_00100"};
const data::Lane* laneById(const MapAnnotations& m, int id) {
  for (const auto& l : m.lanes)
    if (l.id == id) return &l;
  return nullptr;
}
}  // namespace

TEST(NavsimImportMaps, GeoPackageLayersBecomeTheLogMap) {
  const Imported& im = imported();
  ASSERT_EQ(im.importRun3.rc, 0) << im.importRun3.output;
  EXPECT_NE(im.importRun3.output.find("maps from"), std::string::npos) << im.importRun3.output;
  EXPECT_EQ(readDatasetInfo(im.out3).settings.value("has_map", false), true);
  const auto l = readLog(im.out3, kMappedLogs[0]);
  const MapAnnotations& m = l->map;
  // Lanes 1001, 1002, 1101, 3001, 3002 and connectors 2001, 2002; lane 9001 is 5 km away.
  ASSERT_EQ(m.lanes.size(), 7u);
  EXPECT_EQ(laneById(m, 9001), nullptr);
  const data::Lane* a = laneById(m, 1001);
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->roadblock, 100);
  EXPECT_FALSE(a->connector);
  EXPECT_EQ(a->successors, (std::vector<int>{2001}));
  EXPECT_DOUBLE_EQ(a->speedLimit, 8.0);
  EXPECT_NEAR(a->width, 3.5, 1e-3);
  // WGS84 in the GeoPackage, projected back to UTM 11N: the fixture's metres within 0.1 mm.
  ASSERT_EQ(a->centerline.size(), 3u);
  EXPECT_NEAR(a->centerline[0].x(), kX0 - 20, 1e-4);
  EXPECT_NEAR(a->centerline[2].x(), kX0 + 60, 1e-4);
  EXPECT_NEAR(a->centerline[1].y(), kY0, 1e-4);
  ASSERT_EQ(a->polygon.size(), 4u);
  const data::Lane* c = laneById(m, 2001);
  ASSERT_NE(c, nullptr);
  EXPECT_TRUE(c->connector);
  EXPECT_EQ(c->roadblock, 200);
  EXPECT_EQ(c->successors, (std::vector<int>{3001}));
  const data::Lane* onc = laneById(m, 1101);
  ASSERT_NE(onc, nullptr);
  EXPECT_GT(onc->centerline.front().x(), onc->centerline.back().x());  // drives -x
  // Drivable: lane groups 100, 110, 400, intersection 300, car park 500 (id -500); no polygon for
  // the lane group connector (NAVSIM's DAC does not use it).
  std::vector<std::pair<int, bool>> drv;
  for (const auto& d : m.drivable) drv.emplace_back(d.roadblock, d.intersection);
  std::sort(drv.begin(), drv.end());
  EXPECT_EQ(drv, (std::vector<std::pair<int, bool>>{
                     {-500, false}, {100, false}, {110, false}, {300, true}, {400, false}}));
  // Routes and traffic lights (frame 12: 2002 red from k = 10).
  EXPECT_EQ(l->frames[12].annotations.routeRoadblocks, (std::vector<int>{100, 200, 400}));
  const auto l4 = readLog(im.out3, kMappedLogs[1]);
  EXPECT_EQ(l4->frames[12].annotations.routeRoadblocks, (std::vector<int>{100, 400}));
  const std::string text = readFile(logJsonPath(im.out3, kMappedLogs[1]));
  EXPECT_NE(text.find("\"traffic_lights\":[{\"lane_connector\":2001,\"status\":\"green\"},"
                      "{\"lane_connector\":2002,\"status\":\"red\"}]"),
            std::string::npos);
}

TEST(NavsimImportMaps, ImportedScenesScoreEndToEnd) {
  const Imported& im = imported();
  ASSERT_EQ(im.importRun3.rc, 0) << im.importRun3.output;
  const EvalSet set = EvalSet::open(im.out3, "test");
  ASSERT_EQ(set.size(), 34u);  // 2 logs x (30 - 14 + 1) windows
  for (size_t i = 0; i < set.size(); ++i) {
    const Scene& sc = set.scene(i);
    const eval::PdmScene ps = eval::pdmSceneFromScene(sc);
    // Log 4's route [100, 400] has a gap: route correction puts lane group connector 200 back, so
    // connector 2001 is on the route and the centreline runs through the intersection.
    const auto& ids = ps.map.routeLaneIds;
    EXPECT_NE(std::find(ids.begin(), ids.end(), "2001"), ids.end()) << sc.token;
    ASSERT_FALSE(ps.map.routeCentreline.empty());
    EXPECT_NEAR(ps.map.routeCentreline.back().x(), kX0 + 260, 1e-3)
        << sc.token;  // end of lane 3001
    // The logged drive (8 m/s along lane 1001 -> 2001 -> 3001, the lead car 30 m ahead) scores
    // NC = DAC = TTC = C = 1 with full progress.
    const eval::PdmResult r =
        eval::scoreTrajectory(eval::buildMetricCache(ps), eval::expertPoses(sc), "expert");
    EXPECT_EQ(r.noAtFaultCollision, 1.0) << sc.token;
    EXPECT_EQ(r.drivableAreaCompliance, 1.0) << sc.token;
    EXPECT_EQ(r.timeToCollision, 1.0) << sc.token;
    EXPECT_EQ(r.comfort, 1.0) << sc.token;
    EXPECT_GE(r.score, 0.95) << sc.token;
  }
}

TEST(NavsimImportMaps, EvalCsvAndRenderOnImportedScenes) {
  const Imported& im = imported();
  ASSERT_EQ(im.importRun3.rc, 0) << im.importRun3.output;
  const std::string bin = TD_TRAJDIFF_BIN;
  const std::string csv = im.root + "/mapped_expert.csv";
  const RunResult e = run(q(bin) + " eval --data " + q(im.out3) +
                              " --split test --planner expert --quiet --csv " + q(csv),
                          im.root + "/mapped_eval.log");
  ASSERT_EQ(e.rc, 0) << e.output;
  std::istringstream is(readFile(csv));
  std::string line;
  std::getline(is, line);
  EXPECT_EQ(line,
            "token,valid,no_at_fault_collisions,drivable_area_compliance,ego_progress,time_to_"
            "collision_within_bound,comfort,driving_direction_compliance,score,log_name,"
            "scenario_type");
  int rows = 0;
  while (std::getline(is, line)) {
    if (line.empty()) continue;
    ++rows;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    ASSERT_GE(f.size(), 9u) << line;
    EXPECT_EQ(f[1], "True");
    EXPECT_GE(std::stod(f[8]), 0.95) << line;
  }
  EXPECT_EQ(rows, 34);

  // The BEV with --annotations draws the imported map: the same scene renders differently once the
  // log's map is emptied.
  const EvalSet set = EvalSet::open(im.out3, "test");
  const std::string token = set.scene(0).token;
  auto render = [&](const std::string& data, const std::string& png) {
    return run(q(bin) + " render --random-init tiny --data " + q(data) + " --token " + token +
                   " --view bev --annotations --size 160x160 --k 2 --steps 2 --out " + q(png),
               png + ".log");
  };
  const RunResult withMap = render(im.out3, im.root + "/bev_map.png");
  ASSERT_EQ(withMap.rc, 0) << withMap.output;
  const std::string bare = im.root + "/ds_mapped_bare";
  fs::remove_all(bare);
  fs::copy(im.out3, bare, fs::copy_options::recursive);
  for (const char* name : kMappedLogs) {
    nlohmann::json j = nlohmann::json::parse(readFile(logJsonPath(bare, name)));
    j["map"] = {{"lanes", nlohmann::json::array()},
                {"drivable", nlohmann::json::array()},
                {"curbs", nlohmann::json::array()}};
    writeFileAtomic(logJsonPath(bare, name), j.dump());
  }
  const RunResult noMap = render(bare, im.root + "/bev_bare.png");
  ASSERT_EQ(noMap.rc, 0) << noMap.output;
  const cv::Mat a = cv::imread(im.root + "/bev_map.png"), b = cv::imread(im.root + "/bev_bare.png");
  ASSERT_FALSE(a.empty());
  ASSERT_EQ(a.size(), b.size());
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(diff),
            500);  // lanes and road polygons cover much of the 160 x 160 view
}
