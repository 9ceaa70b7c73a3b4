// View tests: golden PNGs of every view on the fixed tiny scene, the trained tiny test checkpoint
// (assets/demo/tiny) and a fixed seed, BEV pixel placement,
// camera near-plane and border clipping, colour bar ends, focal loss, recipes, the video writer,
// and BEV samples coloured by their real PDM score on a hand-built scored scene.
//
// Goldens: tests/renderers/golden/views/<view>.png. A pixel differs when any channel differs by
// more than kChannelTolerance; a view fails when more than kMaxDifferingShare of its pixels differ.
// On failure <view>.actual.png and <view>.diff.png are written next to the golden. Regenerate on
// purpose:
//   TD_UPDATE_GOLDENS=1 ./build-views/tests/renderers/views/test_renderers_views
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <opencv2/videoio.hpp>

#include "engine/core/error.hpp"
#include "engine/data/scene.hpp"
#include "engine/model/config.hpp"
#include "renderers/figure/figure.hpp"
#include "renderers/figure/figure_render.hpp"
#include "studio/scene_service.hpp"
#include "renderers/views/attention_view.hpp"
#include "renderers/views/camera_view.hpp"
#include "renderers/views/filmstrip_view.hpp"
#include "renderers/views/heatmap_view.hpp"
#include "tests/renderers/views/view_test_scene.hpp"

namespace fs = std::filesystem;
using namespace td::render;
namespace rt = td::engine::runtime;

namespace {
constexpr int kChannelTolerance = 40;
constexpr double kMaxDifferingShare = 0.01;

imgui::OffscreenImGui& renderer() {
  static imgui::OffscreenImGui r(320, 240);
  return r;
}

struct Fixture {
  std::unique_ptr<rt::Planner> planner =
      rt::Planner::load(std::string(TD_SOURCE_DIR) + "/assets/demo/tiny/trajdiff_tiny.ckpt");
  td::studio::LoadedScene scene = testscene::testScene(planner->config());
  figure::ModelRun run;
  Fixture() {
    rt::PlanRequest req;
    req.k = 6;
    req.steps = 5;
    req.seed = 3;
    req.captureAttention = true;
    run = td::studio::runModel(*planner, "trajdiff_tiny", scene, req);
  }
};
const Fixture& fixture() {
  static Fixture f;
  return f;
}

void expectGolden(const std::string& name, const Image8& actual) {
  const fs::path dir = fs::path(TD_SOURCE_DIR) / "tests/renderers/golden/views";
  const fs::path golden = dir / (name + ".png");
  const char* update = std::getenv("TD_UPDATE_GOLDENS");
  if ((update && std::string(update) == "1") || !fs::exists(golden)) {
    fs::create_directories(dir);
    writePng(golden.string(), actual);
    if (!(update && std::string(update) == "1"))
      FAIL() << "no golden for " << name << "; wrote " << golden;
    return;
  }
  const Image8 g = readPng(golden.string(), 3);
  ASSERT_EQ(g.width, actual.width) << name;
  ASSERT_EQ(g.height, actual.height) << name;
  Image8 diff = actual;
  size_t differing = 0;
  for (size_t i = 0; i < size_t(g.width) * g.height; ++i) {
    int worst = 0;
    for (int c = 0; c < 3; ++c)
      worst = std::max(worst, std::abs(int(g.pixels[i * 3 + c]) - int(actual.pixels[i * 3 + c])));
    const bool bad = worst > kChannelTolerance;
    differing += bad;
    for (int c = 0; c < 3; ++c)
      diff.pixels[i * 3 + c] = bad ? (c == 0 ? 255 : 0) : uint8_t(actual.pixels[i * 3 + c] / 4);
  }
  const double share = double(differing) / (double(g.width) * g.height);
  if (share > kMaxDifferingShare) {
    writePng((dir / (name + ".actual.png")).string(), actual);
    writePng((dir / (name + ".diff.png")).string(), diff);
  }
  EXPECT_LE(share, kMaxDifferingShare)
      << name << ": " << differing << " pixels differ by more than " << kChannelTolerance
      << "; see " << name << ".actual.png / .diff.png";
}

Image8 renderView(const std::string& view, int w, int h) {
  const auto& f = fixture();
  figure::FigureOptions o;
  o.views = {view};
  o.width = w;
  o.height = h;
  o.annotations = view == "bev";
  return figure::renderFigure(renderer(), o, f.scene, {f.run});
}

bool near(const Image8& im, int x, int y, ImU32 c, int tol = 30) {
  const uint8_t* p = &im.pixels[(size_t(y) * im.width + x) * 3];
  const int r = c & 0xFF, g = (c >> 8) & 0xFF, b = (c >> 16) & 0xFF;
  return std::abs(p[0] - r) <= tol && std::abs(p[1] - g) <= tol && std::abs(p[2] - b) <= tol;
}
}  // namespace

TEST(ViewGolden, EveryView) {
  for (const std::string v : {"bev", "cameras", "heatmap", "attention", "filmstrip"})
    expectGolden(v, renderView(v, 320, 240));
  expectGolden("panel-grid", renderView("panel-grid", 480, 480));
}

TEST(ViewGolden, SameInputSameImage) {
  const Image8 a = renderView("bev", 200, 150), b = renderView("bev", 200, 150);
  EXPECT_EQ(a.pixels, b.pixels);
}

TEST(BevView, TenMetresAheadLandsOnExpectedPixel) {
  // 400 px square spanning 64 m: 6.25 px/m; centre (0, 0) at pixel (200, 200); x forward is up, so
  // (10, 0) is at (200, 200 - 62.5) = (200, 137.5) and (0, 10) (10 m left) at (137.5, 200).
  BevView v;
  v.centreX = 0;
  v.spanMetres = 64;
  v.target.poses = {10, 0, 0};
  v.showLegend = v.showScaleBar = false;
  Style s;
  s.lineWidth = 1.0f;
  const auto t = bevTransform(Rect{0, 0, 400, 400}, 0, 0, 64);
  EXPECT_FLOAT_EQ(t.toPixel(10, 0).x, 200.0f);
  EXPECT_FLOAT_EQ(t.toPixel(10, 0).y, 137.5f);
  EXPECT_FLOAT_EQ(t.toPixel(0, 10).x, 137.5f);
  const Image8 im = renderer().render(400, 400, [&](ImDrawList& dl) {
    drawBev(dl, Rect{0, 0, 400, 400}, v, s);
  });
  EXPECT_TRUE(near(im, 200, 137, s.target));   // the waypoint marker
  EXPECT_TRUE(near(im, 200, 160, s.target));   // the line from the ego to it
  EXPECT_FALSE(near(im, 200, 128, s.target));  // nothing beyond 10 m
  EXPECT_FALSE(near(im, 137, 200, s.target));  // nothing to the left
  // The centroid of the target-coloured pixels ahead of the ego box lies on the centre column.
  double sx = 0, n = 0;
  for (int y = 120; y < 170; ++y)
    for (int x = 180; x < 220; ++x)
      if (near(im, x, y, s.target)) sx += x + 0.5, n += 1;
  ASSERT_GT(n, 0);
  EXPECT_NEAR(sx / n, 200.0, 1.0);
}

TEST(CameraView, ProjectionMatchesPinholeAndDropsPointsBehind) {
  StitchedCamera cam;
  cam.calib =
      testscene::testCamera(1, 200, 100, 100);  // front camera at (1.5, 0, 1.5), fx = fy = 100
  cam.width = 200;
  cam.height = 100;
  // Ego (10, 0, 0) is camera (0, 1.5, 8.5): u = cx = 99.5, v = 100 * 1.5 / 8.5 + 49.5 = 67.147.
  auto segs = projectPolyline(cam, {{10, 0, 0}, {10, -1, 0}});
  ASSERT_EQ(segs.size(), 1u);
  EXPECT_NEAR(segs[0].a.x, 99.5, 1e-4);
  EXPECT_NEAR(segs[0].a.y, 100 * 1.5 / 8.5 + 49.5, 1e-4);
  EXPECT_NEAR(segs[0].depthA, 8.5, 1e-5);
  // A segment wholly behind the camera is dropped; one crossing the camera plane is cut at z =
  // near.
  EXPECT_TRUE(projectPolyline(cam, {{-5, 0, 0}, {-10, 1, 0}}).empty());
  auto cut = projectPolyline(cam, {{-10, 0, 0}, {30, 0, 0}}, 0.5);
  ASSERT_EQ(cut.size(), 1u);
  EXPECT_GE(std::min(cut[0].depthA, cut[0].depthB), 0.5f - 1e-4f);
  // A segment leaving the image on the right is clipped at the border (u = width - 0.5).
  auto side = projectPolyline(cam, {{10, 0, 1.5}, {10, -40, 1.5}});
  ASSERT_EQ(side.size(), 1u);
  EXPECT_NEAR(std::max(side[0].a.x, side[0].b.x), 199.5, 1e-3);

  // Rendered: a trajectory going backwards leaves no pixel of its colour in the image.
  CameraView v;
  v.imageWidth = 200;
  v.imageHeight = 100;
  v.layout.cameras = {cam};
  v.layout.totalWidth = 200;
  v.layout.height = 100;
  v.showLegend = false;
  const ImU32 red = IM_COL32(255, 0, 0, 255);
  v.trajectories.push_back({Trajectory{{-5, 0, 0, -10, 0, 0, -20, 1, 0}}, red, 3.0f, ""});
  Style s;
  const Image8 im = renderer().render(200, 100, [&](ImDrawList& dl) {
    drawCameras(dl, Rect{0, 0, 200, 100}, v, s);
  });
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 200; ++x) ASSERT_FALSE(near(im, x, y, red, 60)) << x << "," << y;
  // The same trajectory forwards is drawn through (99.5, 67.1) (pixel 99/100, 67).
  v.trajectories[0].traj = Trajectory{{5, 0, 0, 10, 0, 0, 20, 0, 0}};
  const Image8 fw = renderer().render(200, 100, [&](ImDrawList& dl) {
    drawCameras(dl, Rect{0, 0, 200, 100}, v, s);
  });
  EXPECT_TRUE(near(fw, 99, 67, red, 60) || near(fw, 100, 67, red, 60));
}

TEST(ColorBar, EndsMatchTheDataRange) {
  HeatmapView h;
  h.size = 2;
  h.predicted = {0.1f, 0.7f, 0.3f, 0.2f};
  h.target = {0.0f, 0.9f, 0.5f, 0.4f};
  double lo, hi;
  heatmapRange(h, lo, hi);
  EXPECT_DOUBLE_EQ(lo, 0.0);
  EXPECT_NEAR(hi, 0.9, 1e-7);
  Style s;
  ColorBar bar{Colormap::kMagma, lo, hi, ""};
  const Image8 im = renderer().render(100, 140, [&](ImDrawList& dl) {
    drawColorBar(dl, s, Rect{10, 20, 40, 100}, bar);
  });
  const auto top = colormapRgb(Colormap::kMagma, 1.0), bottom = colormapRgb(Colormap::kMagma, 0.0);
  EXPECT_TRUE(near(im, 16, 20, IM_COL32(top[0], top[1], top[2], 255), 3));
  EXPECT_TRUE(near(im, 16, 119, IM_COL32(bottom[0], bottom[1], bottom[2], 255), 3));
  EXPECT_FALSE(near(im, 16, 119, IM_COL32(top[0], top[1], top[2], 255), 30));
}

TEST(HeatmapView, FocalLossHandComputed) {
  // y = 1 cell: (1 - 0.5)^2 ln 0.5 = -0.173287; y = 0.5 cell: (0.5)^4 0.2^2 ln 0.8 = -0.000557859.
  using td::studio::gaussianFocalLoss;
  EXPECT_NEAR(gaussianFocalLoss({0.5f, 0.2f}, {1.0f, 0.5f}), 0.1732868 + 0.000557859, 1e-6);
  // No positives: normalised by 1.
  EXPECT_NEAR(gaussianFocalLoss({0.5f}, {0.0f}), -0.25 * std::log(0.5), 1e-6);
  EXPECT_THROW(gaussianFocalLoss({0.5f}, {}), td::engine::Error);
}

TEST(AttentionView, RowMeanAndRollout) {
  rt::AttentionMap a;
  a.module = "dit.cross";
  a.heads = 2, a.queries = 1, a.keys = 2;
  a.weights = {1, 0, 0, 1};  // head 0 -> key 0, head 1 -> key 1
  EXPECT_EQ(attentionRow(a, -1, 0), (std::vector<float>{0.5f, 0.5f}));
  EXPECT_EQ(attentionRow(a, 1, 0), (std::vector<float>{0.0f, 1.0f}));
  EXPECT_THROW(attentionRow(a, 2, 0), td::engine::Error);
  rt::AttentionMap q;
  q.module = "qformer.cross";
  q.heads = 1, q.queries = 2, q.keys = 3;
  q.weights = {1, 0, 0, 0, 0.5f, 0.5f};
  EXPECT_EQ(attentionRollout(a, q, 0), (std::vector<float>{0.5f, 0.25f, 0.25f}));
}

TEST(ScaleBar, RoundLength) {
  EXPECT_DOUBLE_EQ(scaleBarMetres(6.25, 400), 10.0);  // wants 12.8 m -> 10 m
  EXPECT_DOUBLE_EQ(scaleBarMetres(10, 400), 5.0);     // wants 8 m -> 5 m
  EXPECT_DOUBLE_EQ(scaleBarMetres(2, 1000), 100.0);   // wants 100 m
}

TEST(Figure, LayoutColumnsAndViews) {
  figure::FigureOptions o;
  o.views = {"cameras", "bev"};
  o.width = 1000;
  o.height = 600;
  const auto p = figure::layoutFigure(o, 2, 4.0);
  ASSERT_EQ(p.size(), 4u);
  EXPECT_EQ(p[0].view, "cameras");
  EXPECT_LT(p[0].rect.y, p[1].rect.y);  // cameras above BEV
  EXPECT_EQ(p[2].column, 1);
  EXPECT_GE(p[2].rect.x, 500.0f);
  EXPECT_THROW(figure::expandViews({"nope"}), td::engine::Error);
}

TEST(Figure, RecipeRoundTripAndWorstTokens) {
  figure::Recipe r;
  r.data = "/d";
  r.tokens = {"a", "b"};
  r.figure.views = {"bev", "heatmap"};
  r.figure.coloring = SampleColoring::kStep;
  r.k = 4;
  r.seed = 9;
  r.noiseScale = 0.25;
  r.out = "x_{token}.png";
  const auto back = figure::recipeFromJson(figure::recipeToJson(r), "mem.json");
  EXPECT_EQ(figure::recipeToJson(back), figure::recipeToJson(r));
  EXPECT_DOUBLE_EQ(back.noiseScale, 0.25);
  EXPECT_DOUBLE_EQ(figure::recipeFromJson(nlohmann::json::object(), "f.json").noiseScale, -1.0);
  EXPECT_THROW(figure::recipeFromJson(nlohmann::json{{"noise_scale", 0}}, "f.json"),
               td::engine::InputError);
  EXPECT_THROW(figure::recipeFromJson(nlohmann::json{{"colour", 1}}, "f.json"),
               td::engine::InputError);
  EXPECT_EQ(figure::batchPath("x_{token}.png", "t1", true), "x_t1.png");
  EXPECT_EQ(figure::batchPath("out/fig.png", "t1", true), "out/fig_t1.png");
  EXPECT_EQ(figure::batchPath("out/fig.png", "t1", false), "out/fig.png");

  const fs::path csv = fs::temp_directory_path() / "td_views_eval.csv";
  std::ofstream(csv)
      << "token,valid,score\nt1,True,0.9\nt2,True,0.1\nt3,True,0.5\naverage,True,0.5\n";
  EXPECT_EQ(figure::worstTokens(csv.string(), "score", 2), (std::vector<std::string>{"t2", "t3"}));
  EXPECT_THROW(figure::worstTokens(csv.string(), "pdms", 2), td::engine::InputError);
  fs::remove(csv);
}

TEST(Figure, VideoHasOneFramePerStep) {
  const fs::path out = fs::temp_directory_path() / "td_views_video.mp4";
  {
    figure::VideoWriter w(out.string(), 64, 48, 4);
    Image8 f;
    f.width = 64, f.height = 48, f.channels = 3;
    for (int i = 0; i < 3; ++i) {
      f.pixels.assign(64 * 48 * 3, uint8_t(60 * i));
      w.add(f);
    }
    w.close();
  }
  cv::VideoCapture cap(out.string());
  ASSERT_TRUE(cap.isOpened());
  // H.264 (browsers and slide tools play it; MPEG-4 Part 2 they do not): FFmpeg reports the
  // stream's codec tag as avc1 or h264.
  const int tag = int(cap.get(cv::CAP_PROP_FOURCC));
  std::string fourcc;
  for (int i = 0; i < 4; ++i) fourcc += char(std::tolower((tag >> (8 * i)) & 0xFF));
  EXPECT_TRUE(fourcc == "avc1" || fourcc == "h264") << "codec tag '" << fourcc << "'";
  int n = 0;
  cv::Mat m;
  while (cap.read(m)) ++n;
  EXPECT_EQ(n, 3);
  fs::remove(out);
}

namespace {
// A straight two-lane road along +x (lanes y = 0 and y = 3.5, drivable y in [-1.75, 5.25]) with a
// 4 m/s speed limit, no other road users, and an ego driving lane y = 0 at 4 m/s (2 m per frame):
// the current frame (3) has the ego at x = 6. With `withMap` false the log has no map at all, as
// NAVSIM logs imported without one.
td::engine::data::Scene scoredScene(bool withMap) {
  namespace data = td::engine::data;
  auto log = std::make_shared<data::Log>();
  log->name = "hand-built";
  if (withMap) {
    for (int i = 0; i < 2; ++i) {
      data::Lane l;
      l.id = 10 + i;
      l.roadblock = 1;
      l.speedLimit =
          4.0;  // PDM-Closed keeps 4 m/s: the expert-like sample's progress is the EP max
      const double y = 3.5 * i;
      l.centerline = {{-20, y}, {50, y}, {120, y}};
      l.polygon = {{-20, y - 1.75}, {120, y - 1.75}, {120, y + 1.75}, {-20, y + 1.75}};
      log->map.lanes.push_back(l);
    }
    log->map.drivable.push_back({1, false, {{-20, -1.75}, {120, -1.75}, {120, 5.25}, {-20, 5.25}}});
  }
  for (int i = 0; i < data::kSceneFrames; ++i) {
    data::Frame f;
    char tok[17];
    std::snprintf(tok, sizeof tok, "00000000000000%02d", i);
    f.token = tok;
    f.ego.pose = td::engine::Pose2(2.0 * i, 0.0, 0.0);
    f.ego.vx = 4.0;
    f.annotations.routeRoadblocks = {1};
    log->frames.push_back(f);
  }
  data::Scene scene;
  scene.log = log;
  scene.firstFrame = 0;
  scene.token = scene.current().token;
  return scene;
}

// Two hand-made samples in the ego frame: 0 follows the lane at the logged 4 m/s (the expert's
// own future: x = 2, 4, ..., 16 m), 1 veers right to y = -12.8 m, far off the drivable area.
std::vector<Trajectory> onAndOffRoad() {
  Trajectory on, off;
  for (int i = 1; i <= 8; ++i) {
    on.poses.insert(on.poses.end(), {2.0f * i, 0.0f, 0.0f});
    off.poses.insert(off.poses.end(), {2.0f * i, -0.2f * i * i, std::atan(-0.2f * i)});
  }
  return {on, off};
}
}  // namespace

TEST(BevScore, OffRoadSampleScoresZeroExpertLikeScoresHigh) {
  const auto cache = td::studio::pdmCacheOf(scoredScene(true));
  const auto scores = td::studio::pdmScores(*cache, onAndOffRoad(), "hand-made");
  ASSERT_EQ(scores.size(), 2u);
  // PDMS = NC * DAC * DDC * (5 TTC + 2 C + 5 EP) / 12: leaving the drivable area makes DAC 0.
  EXPECT_EQ(scores[1], 0.0f);
  // No road users (NC = TTC = 1), on the road (DAC = DDC = 1), constant speed (C = 1), and as far
  // as PDM-Closed at the 4 m/s limit (EP ~ 1): close to the maximum of 1.
  EXPECT_GE(scores[0], 0.95f);
  EXPECT_LE(scores[0], 1.0f);
  // A sample of the wrong length is refused, naming it.
  Trajectory shortOne;
  shortOne.poses = {1, 0, 0};
  try {
    td::studio::pdmScores(*cache, {shortOne}, "hand-made");
    FAIL() << "a 1-pose sample was scored";
  } catch (const td::engine::Error& e) {
    EXPECT_NE(std::string(e.what()).find("hand-made sample 0 has 1 poses"), std::string::npos)
        << e.what();
  }
}

TEST(BevScore, FigureColoursSamplesByPdmsOnAZeroToOneBar) {
  const auto& f = fixture();
  const figure::SceneVisual& scene = f.scene;  // the view tests' scene, scored on the hand-built road
  const auto cache = td::studio::pdmCacheOf(scoredScene(true));
  figure::ModelRun run;
  run.name = "hand-made";
  const auto samples = onAndOffRoad();
  run.plan.k = 2;
  run.plan.numPoses = 8;
  for (const auto& s : samples)
    run.plan.trajectories.insert(run.plan.trajectories.end(), s.poses.begin(), s.poses.end());
  run.plan.chosen = -1;  // no chosen-plan overlay on top of the sample colours
  figure::ModelRun unscored = run;
  td::studio::scoreRun(run, *cache);  // no trace: entry 0 is the plan's own output

  figure::FigureOptions o;
  o.views = {"bev"};
  o.width = 320;
  o.height = 240;
  o.coloring = SampleColoring::kScore;
  const Image8 im = figure::renderFigure(renderer(), o, scene, {run});
  const auto panels = figure::layoutFigure(o, 1, 4.0);
  ASSERT_EQ(panels.size(), 1u);
  const auto t = bevTransform(panels[0].rect, o.bev.centreX, o.bev.centreY, o.bev.span);
  const auto scores = td::studio::pdmScores(*cache, samples, "hand-made");
  ASSERT_EQ(run.stepScores.size(), 1u);
  EXPECT_EQ(run.stepScores[0], scores);
  // The final waypoint markers carry the colour of their PDMS on [0, 1]: the off-road sample the
  // colour map's low end, the expert-like one (near) its high end.
  const ImVec2 onPx = t.toPixel(16, 0), offPx = t.toPixel(16, -12.8f);
  // Samples are drawn with alpha 220 over the BEV background.
  auto drawn = [&](double pdms) {
    const ImU32 c = colormapU32(o.style.sequential, pdms), bg = o.style.background;
    ImU32 out = 0xFF000000u;
    for (int sh = 0; sh < 24; sh += 8) {
      const double v = (220.0 * ((c >> sh) & 0xFF) + 35.0 * ((bg >> sh) & 0xFF)) / 255.0;
      out |= ImU32(std::lround(v)) << sh;
    }
    return out;
  };
  EXPECT_TRUE(near(im, int(offPx.x), int(offPx.y), drawn(0.0), 12));
  EXPECT_TRUE(near(im, int(onPx.x), int(onPx.y), drawn(scores[0]), 12));
  EXPECT_FALSE(near(im, int(offPx.x), int(offPx.y), drawn(1.0), 60));
  EXPECT_FALSE(near(im, int(onPx.x), int(onPx.y), drawn(0.0), 60));

  // Without scores the figure refuses to colour by score rather than invent one; the studio's
  // fallback (effectiveColoring) is sample colours.
  EXPECT_THROW(figure::renderFigure(renderer(), o, scene, {unscored}), td::engine::Error);
  EXPECT_EQ(figure::effectiveColoring(unscored, 0, SampleColoring::kScore), SampleColoring::kSample);
  EXPECT_EQ(figure::effectiveColoring(run, 0, SampleColoring::kScore), SampleColoring::kScore);
}

TEST(BevScore, MaplessSceneFailsWithOneLineNamingTheToken) {
  try {
    td::studio::pdmCacheOf(scoredScene(false));
    FAIL() << "a scene without a map was scored";
  } catch (const td::engine::Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("scene '0000000000000003' cannot be PDM-scored"), std::string::npos) << msg;
    EXPECT_NE(msg.find("no map annotations"), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}
