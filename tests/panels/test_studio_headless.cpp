// The real StudioApp on OSMesa on a generated tiny dataset with the trained tiny test checkpoint
// (assets/demo/tiny), driven by scripted keys, clicks and slider drags addressed by widget id: the
// session state after the input, the layout through resizes, export against the screen, and golden
// screenshots at three sizes (TD_UPDATE_GOLDENS=1 rewrites them).

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "app/commands.hpp"
#include "studio/session.hpp"
#include "app/settings.hpp"
#include "app/studio_app.hpp"
#include "app/studio_input.hpp"
#include "app/studio_script.hpp"
#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "panels/file_browser.hpp"
#include "panels/layout.hpp"
#include "panels/plot.hpp"
#include "panels/probe.hpp"
#include "panels/render_cache.hpp"
#include "panels/scene_order.hpp"
#include "panels/view_models.hpp"
#include "renderers/color/png_io.hpp"
#include "renderers/figure/figure_render.hpp"
#include "renderers/imgui/imgui_gl3.hpp"
#include "renderers/views/filmstrip_view.hpp"
#include "tests/panels/rect_overlap.hpp"
#include "tests/studio/tiny_world.hpp"

namespace fs = std::filesystem;
using namespace td;

namespace {

// ---- the whole studio on OSMesa ----------------------------------------------------------------

class StudioHeadless : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    s_dir = (fs::temp_directory_path() / ("td_studio_panels_" + std::to_string(::getpid()))).string();
    fs::remove_all(s_dir);
    generateTinyWorld(s_dir);
  }
  static void TearDownTestSuite() { fs::remove_all(s_dir); }

  static app::StudioOptions options(const std::string& script) {
    app::StudioOptions o;
    o.backend = "osmesa";
    o.width = 1280;
    o.height = 720;
    o.session.dataDir = s_dir + "/data";
    // The trained tiny test checkpoint (assets/demo/tiny): the screenshots show a trained model.
    o.session.checkpoints = {std::string(TD_SOURCE_DIR) + "/assets/demo/tiny/trajdiff_tiny.ckpt"};
    o.session.params.k = 4;
    o.session.params.steps = 3;
    o.session.params.seed = 1;
    o.fixedDeltaTime = true;
    const std::string file = s_dir + "/script.txt";
    engine::writeFileAtomic(file, script);
    o.script = file;
    return o;
  }
  static int runAll(app::StudioApp& a) {
    for (int i = 0; i < 2000; ++i)
      if (!a.frame()) return i;
    return -1;
  }
  static std::string s_dir;
};
std::string StudioHeadless::s_dir;

TEST_F(StudioHeadless, KeysClicksAndDragsChangeTheSession) {
  const std::string shot = s_dir + "/studio.png";
  app::StudioApp a(options(
      "settle\n"
      "key Right\nkey Right\nsettle\n"          // two scenes on
      "key Left\nsettle\n"                       // one back: scene 1
      "key Down\nkey Down\n"                     // final step 3 -> 1
      "click Metrics/sample2\n"                  // highlight sample 2
      "drag 0 Denoising timeline/step\n"         // slider to step 0
      "key Up\n"                                 // step 1
      "char ?\nwait 2\n"                         // help overlay
      "screenshot " + shot + "\nquit\n"));
  ASSERT_GE(runAll(a), 0) << "the script never quit";
  const auto st = a.stateJson();
  EXPECT_EQ(st["script_error"], "") << st.dump(2);
  EXPECT_EQ(st["scene_index"], 1);
  EXPECT_EQ(st["num_steps"], 3);
  EXPECT_EQ(st["step"], 1);
  EXPECT_EQ(st["highlight"], 2);
  EXPECT_EQ(st["help"], true);
  EXPECT_EQ(st["models"][0]["k"], 4);
  EXPECT_EQ(st["models"][0]["scored_samples"], 4);
  EXPECT_TRUE(st["errors"].empty()) << st.dump(2);
  // Going back to a scene is a cache hit: plans for scenes 0, 2 and 1.
  EXPECT_GE(int(st["cached_plans"]), 3);

  const auto img = render::readPng(shot);
  ASSERT_EQ(img.width, 1280);
  const std::string golden = std::string(TD_SOURCE_DIR) + "/tests/panels/golden/studio_osmesa.png";
  if (std::getenv("TD_UPDATE_GOLDENS") || !fs::exists(golden)) {
    fs::copy_file(shot, golden, fs::copy_options::overwrite_existing);
    GTEST_SKIP() << "golden written: " << golden;
  }
  const auto ref = render::readPng(golden);
  ASSERT_EQ(ref.width, img.width);
  ASSERT_EQ(ref.height, img.height);
  size_t differ = 0;
  for (size_t i = 0; i < img.pixels.size(); i += 3) {
    int d = 0;
    for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(int(img.pixels[i + c]) - int(ref.pixels[i + c])));
    differ += d > 48;
  }
  // Timings in the status bar differ run to run; everything else must match.
  EXPECT_LT(double(differ) / (img.width * img.height), 0.01) << differ << " pixels differ";
}

TEST_F(StudioHeadless, WhatIfReplanAndResumeFromDraggedWaypoint) {
  app::StudioApp a(options("settle\nquit\n"));
  ASSERT_GE(runAll(a), 0);
  studio::Session& s = a.session();
  studio::PlanParams p = s.params();
  p.k = 3;
  p.seed = 9;
  p.command = 0;
  s.apply(studio::cmd::SetParams{p});
  ASSERT_TRUE(s.settle());
  ASSERT_TRUE(s.plan(0) && s.plan(0)->run);
  EXPECT_EQ(s.plan(0)->run->plan.k, 3);
  const auto base = s.plan(0)->run;
  // Drag waypoint 7 of sample 1 at step 1 to (30, 5) and resume.
  studio::WaypointEdit e;
  e.step = 1, e.sample = 1, e.pose = 7, e.x = 30, e.y = 5;
  s.apply(studio::cmd::Resume{0, e});
  ASSERT_TRUE(s.settle());
  ASSERT_TRUE(s.edit(0).has_value());
  const auto& run = s.plan(0)->run;
  ASSERT_NE(run, base);
  const auto& tr = run->plan.trace;
  EXPECT_EQ(tr.numSteps, base->plan.trace.numSteps);
  // Entry 0 is the base's; entry 1 carries the edited waypoint.
  EXPECT_FLOAT_EQ(tr.xtAt(0, 1)[0], base->plan.trace.xtAt(0, 1)[0]);
  EXPECT_FLOAT_EQ(tr.xtAt(1, 1)[7 * 3], 30.0f);
  EXPECT_FLOAT_EQ(tr.xtAt(1, 1)[7 * 3 + 1], 5.0f);
  EXPECT_FLOAT_EQ(tr.xtAt(1, 0)[0], base->plan.trace.xtAt(1, 0)[0]);  // other samples untouched
}

// The What-if panel's bf16 checkbox and Replan: the session plans again with bf16 products.
TEST_F(StudioHeadless, WhatIfBf16CheckboxReplansInBf16) {
  auto o = options("settle\nclick What if/bf16\nclick What if/replan\nsettle\nquit\n");
  o.settingsDir = s_dir + "/whatif_settings";  // the What if panel open (it starts closed)
  fs::create_directories(o.settingsDir);
  engine::writeFileAtomic(o.settingsDir + "/studio.json", "{\"panels\": {\"What if\": true}}");
  app::StudioApp a(o);
  ASSERT_GE(runAll(a), 0) << "the script never quit";
  const auto st = a.stateJson();
  EXPECT_EQ(st["script_error"], "") << st.dump(2);
  EXPECT_EQ(st["precision"], "bf16");
  EXPECT_EQ(st["models"][0]["k"], 4);
  EXPECT_TRUE(st["errors"].empty()) << st.dump(2);
  EXPECT_GE(int(st["cached_plans"]), 2);  // the fp32 plan and the bf16 one
  // The bf16 plan really ran in bf16: its heatmap (from the bf16 backbone) is not the fp32 one.
  studio::Session& s = a.session();
  ASSERT_TRUE(s.plan(0) && s.plan(0)->run);
  const std::vector<float> bf16Heatmap = s.plan(0)->run->plan.heatmap;
  ASSERT_FALSE(bf16Heatmap.empty());
  studio::PlanParams p = s.params();
  p.precision = "fp32";
  s.apply(studio::cmd::SetParams{p});
  ASSERT_TRUE(s.settle());
  ASSERT_TRUE(s.plan(0) && s.plan(0)->run);
  EXPECT_NE(s.plan(0)->run->plan.heatmap, bf16Heatmap);
}

TEST_F(StudioHeadless, BadInputShowsErrorsAndKeepsRunning) {
  // A corrupt checkpoint and a config mismatch (small next to tiny), then a scene whose camera
  // files are gone: errors in the session, the app keeps drawing, nothing crashes.
  engine::writeFileAtomic(s_dir + "/bad.pt", "not a checkpoint");
  auto o = options("settle\nwait 2\nquit\n");
  o.session.checkpoints = {"random-init:tiny", s_dir + "/bad.pt", "random-init:small"};
  app::StudioApp a(o);
  ASSERT_GE(runAll(a), 0);
  const auto st = a.stateJson();
  std::string all;
  for (const auto& e : st["errors"]) all += e.get<std::string>() + "\n";
  EXPECT_NE(all.find("bad.pt' does not load"), std::string::npos) << all;
  EXPECT_NE(all.find("config mismatch"), std::string::npos) << all;
  EXPECT_EQ(st["models"][0]["usable"], true);
  EXPECT_EQ(st["models"][0]["k"], 4);  // the good model still planned

  // Remove the sensor files of every scene but the first, then step to the second scene.
  studio::Session& s = a.session();
  int removed = 0;
  for (const auto& f : fs::recursive_directory_iterator(s_dir + "/data"))
    if (f.is_regular_file() && (f.path().extension() == ".jpg" || f.path().extension() == ".png"))
      fs::rename(f.path(), f.path().string() + ".gone"), ++removed;
  ASSERT_GT(removed, 0);
  s.apply(studio::cmd::SelectScene{3});
  s.settle();
  for (int i = 0; i < 3; ++i) a.frame();
  EXPECT_FALSE(s.sceneError().empty());
  EXPECT_EQ(s.scene(), nullptr);
  for (const auto& f : fs::recursive_directory_iterator(s_dir + "/data"))
    if (f.path().extension() == ".gone")
      fs::rename(f.path(), f.path().string().substr(0, f.path().string().size() - 5));
}

TEST_F(StudioHeadless, DefaultLayoutFits1600x900OnFirstStart) {
  // No settings dir, so no imgui.ini: the first-start layout at the screen size.
  auto o = options("settle\nwait 2\nquit\n");
  o.width = 1600, o.height = 900;
  app::StudioApp a(o);
  ASSERT_GE(runAll(a), 0);
  auto st = a.stateJson();
  const double menu = st["menu_bar_height"], status = st["status_bar_height"];
  EXPECT_DOUBLE_EQ(menu, 19);  // 13 px font + 2 x 3 px frame padding
  EXPECT_DOUBLE_EQ(status, 23);
  const auto& w = st["windows"];
  ASSERT_EQ(w.size(), 7u) << w.dump();  // the default-open panels
  auto rectOf = [](const nlohmann::json& j) {
    return render::Rect{j[0].get<float>(), j[1].get<float>(), j[2].get<float>(), j[3].get<float>()};
  };
  std::vector<std::pair<std::string, render::Rect>> rects;
  for (auto it = w.begin(); it != w.end(); ++it) rects.emplace_back(it.key(), rectOf(it.value()));
  for (size_t i = 0; i < rects.size(); ++i) {
    const auto& [name, r] = rects[i];
    EXPECT_GE(r.x, 0) << name;
    EXPECT_GE(r.y, menu) << name << " under the menu bar";
    EXPECT_LE(r.x + r.w, 1600) << name << " cut off on the right";
    EXPECT_LE(r.y + r.h, 900 - status) << name << " under the status bar";
    EXPECT_GE(r.w, 300) << name;
    EXPECT_GE(r.h, 200) << name;
    for (size_t j = i + 1; j < rects.size(); ++j)
      EXPECT_FALSE(overlaps(r, rects[j].second)) << name << " overlaps " << rects[j].first;
  }
  const auto bev = rectOf(w["BEV"]);
  EXPECT_FLOAT_EQ(bev.x, 330);
  EXPECT_FLOAT_EQ(bev.w, 520);
  // The on-demand panels open inside the screen too.
  for (auto& p : a.panels()) p->open = true;
  a.frame();
  a.frame();
  st = a.stateJson();
  EXPECT_EQ(st["windows"].size(), a.panels().size());
  for (auto it = st["windows"].begin(); it != st["windows"].end(); ++it) {
    const auto r = rectOf(it.value());
    EXPECT_TRUE(r.x >= 0 && r.y >= menu && r.x + r.w <= 1600 && r.y + r.h <= 900 - status)
        << it.key() << " " << it.value().dump();
  }
}

TEST_F(StudioHeadless, RenderCacheDrawsWhatDirectDrawingDraws) {
  // The same frame with the canvas cache on (FBO textures) and off (straight into the window's
  // draw lists): the pixels agree outside the status bar (whose frame time differs). Every panel
  // open, two checkpoints (compare side by side), the what-if BEV on top.
  auto o = options("settle\nquit\n");
  o.session.checkpoints = {"random-init:tiny", "random-init:tiny"};
  app::StudioApp a(o);
  for (auto& p : a.panels()) p->open = true;
  ASSERT_GE(runAll(a), 0);
  a.keepLastFrame(true);
  a.commands().push(studio::cmd::SetStep{1});
  a.frame();
  a.frame();  // step 1 again: drawn from the cache
  const auto cached = a.lastFrame();
  panels::RenderCache::setEnabled(false);
  a.frame();
  const auto direct = a.lastFrame();
  panels::RenderCache::setEnabled(true);
  ASSERT_EQ(cached.pixels.size(), direct.pixels.size());
  if (std::getenv("TD_DUMP_CACHE_TEST")) {
    render::writePng("/tmp/cache_on.png", cached);
    render::writePng("/tmp/cache_off.png", direct);
  }
  size_t differ = 0, compared = 0;
  for (int y = 0; y < cached.height - 30; ++y)
    for (int x = 0; x < cached.width; ++x, ++compared) {
      const size_t i = (size_t(y) * cached.width + x) * 3;
      int d = 0;
      for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(int(cached.pixels[i + c]) - int(direct.pixels[i + c])));
      differ += d > 8;
    }
  EXPECT_LT(double(differ) / double(compared), 0.0005) << differ << " of " << compared << " pixels differ";
}

TEST_F(StudioHeadless, ExportPngAndMp4RunOffTheUiThread) {
  app::StudioApp a(options("settle\nquit\n"));
  ASSERT_GE(runAll(a), 0);
  studio::Session& s = a.session();
  const std::string png = s_dir + "/export.png", mp4 = s_dir + "/export.mp4";
  using Kind = studio::ExportRequest::Kind;
  a.commands().push(studio::cmd::Export{{Kind::kPng, png, {"bev", "cameras"}, 0}});
  a.frame();
  a.commands().push(studio::cmd::Export{{Kind::kVideo, mp4, {"bev"}, 5}});  // behind the PNG
  // The UI keeps drawing frames while the export thread renders (4 MP4 frames: steps 0..3).
  int framesWhileExporting = 0;
  bool sawProgress = false;
  for (int i = 0; i < 20000 && (i < 2 || s.exportStatus().running); ++i) {
    a.frame();
    if (s.exportStatus().running) {
      ++framesWhileExporting;
      sawProgress |= s.exportStatus().path == mp4 && s.exportStatus().total == 4;
    }
  }
  EXPECT_FALSE(s.exportStatus().running);
  EXPECT_GE(framesWhileExporting, 2);
  EXPECT_TRUE(sawProgress);
  EXPECT_EQ(s.exportStatus().lastError, "");
  EXPECT_TRUE(s.errors().empty()) << s.errors().front();
  ASSERT_EQ(s.exported().size(), 2u);
  EXPECT_EQ(s.exported()[0], png);
  EXPECT_EQ(s.exported()[1], mp4);
  const auto img = render::readPng(png);
  EXPECT_EQ(img.width, 1280);
  EXPECT_EQ(img.height, 720);
  {
    // The same figure as `trajdiff render` draws it (renderers/figure renderFigure): final step,
    // default camera and colouring, as the session stood.
    render::figure::FigureOptions fo;
    fo.views = {"bev", "cameras"};
    fo.width = 1280;
    fo.height = 720;
    render::imgui::OffscreenImGui off(1280, 720);
    const auto ref = render::figure::renderFigure(off, fo, *s.scene(), {*s.plan(0)->run});
    ASSERT_EQ(ref.pixels.size(), img.pixels.size());
    size_t differ = 0;
    for (size_t i = 0; i < img.pixels.size(); ++i) differ += std::abs(int(img.pixels[i]) - int(ref.pixels[i])) > 2;
    EXPECT_EQ(differ, 0u) << "the studio's export differs from renderFigure";
  }
  ASSERT_TRUE(fs::exists(mp4));
  EXPECT_GT(fs::file_size(mp4), 1000u);
  for (const auto& f : fs::directory_iterator(s_dir))
    EXPECT_EQ(f.path().filename().string().rfind(".tmp", 0), std::string::npos) << f.path();
}

TEST_F(StudioHeadless, ExportCancelLeavesNoFileAndBadViewIsAnError) {
  app::StudioApp a(options("settle\nquit\n"));
  ASSERT_GE(runAll(a), 0);
  studio::Session& s = a.session();
  const std::string mp4 = s_dir + "/cancelled.mp4";
  using Kind = studio::ExportRequest::Kind;
  a.commands().push(studio::cmd::Export{{Kind::kVideo, mp4, {"bev"}, 4}});
  a.commands().push(studio::cmd::CancelExport{});  // cancelled in the frame that queued it
  a.frame();
  ASSERT_TRUE(a.waitExports(60));
  a.frame();
  EXPECT_FALSE(s.exportStatus().running);
  EXPECT_EQ(s.exportStatus().lastError, "cancelled");
  EXPECT_FALSE(fs::exists(mp4));
  EXPECT_TRUE(s.exported().empty());
  EXPECT_TRUE(s.errors().empty());
  for (const auto& f : fs::directory_iterator(s_dir))
    EXPECT_EQ(f.path().filename().string().rfind(".tmp", 0), std::string::npos) << f.path();
  a.commands().push(studio::cmd::Export{{Kind::kPng, s_dir + "/bad.png", {"no-such-view"}, 0}});
  a.frame();
  ASSERT_FALSE(s.errors().empty());
  EXPECT_NE(s.errors().back().find("no-such-view"), std::string::npos) << s.errors().back();
  EXPECT_FALSE(fs::exists(s_dir + "/bad.png"));
}

TEST_F(StudioHeadless, UnknownWidgetFailsTheScriptCleanly) {
  app::StudioApp a(options("settle\nclick Nowhere/button\nquit\n"));
  ASSERT_GE(runAll(a), 0);
  EXPECT_NE(std::string(a.stateJson()["script_error"]).find("no widget 'Nowhere/button'"),
            std::string::npos);
  EXPECT_EQ(a.run(), 1);
}

// ---- layout that survives resizing, and a broken saved layout ----------------------------------

namespace {
std::vector<std::pair<std::string, render::Rect>> windowRects(const nlohmann::json& st) {
  std::vector<std::pair<std::string, render::Rect>> out;
  for (auto it = st["windows"].begin(); it != st["windows"].end(); ++it) {
    const auto& j = it.value();
    out.emplace_back(it.key(), render::Rect{j[0].get<float>(), j[1].get<float>(),
                                            j[2].get<float>(), j[3].get<float>()});
  }
  return out;
}
// Every default panel open, on screen, between the bars, and no two overlapping.
void expectTiled(const nlohmann::json& st, float w, float h, const std::string& when) {
  const auto rects = windowRects(st);
  ASSERT_EQ(rects.size(), 7u) << when << ": " << st["windows"].dump();
  const float menu = st["menu_bar_height"], status = st["status_bar_height"];
  for (size_t i = 0; i < rects.size(); ++i) {
    const auto& [name, r] = rects[i];
    EXPECT_GT(r.w, 8) << when << " " << name;
    EXPECT_GT(r.h, 8) << when << " " << name;
    EXPECT_GE(r.x, 0) << when << " " << name;
    EXPECT_GE(r.y, menu - 0.5f) << when << " " << name;
    EXPECT_LE(r.x + r.w, w + 0.5f) << when << " " << name;
    EXPECT_LE(r.y + r.h, h - status + 0.5f) << when << " " << name;
    for (size_t j = i + 1; j < rects.size(); ++j)
      EXPECT_FALSE(overlaps(r.inset(0.5f), rects[j].second.inset(0.5f)))
          << when << ": " << name << " overlaps " << rects[j].first;
  }
}
}  // namespace

TEST_F(StudioHeadless, LayoutReflowsThrough400x300AndBack) {
  auto o = options("settle\nquit\n");
  o.width = 1600, o.height = 900;
  app::StudioApp a(o);
  ASSERT_GE(runAll(a), 0);
  expectTiled(a.stateJson(), 1600, 900, "1600x900");
  const auto before = a.stateJson()["windows"];
  a.resize(400, 300);
  for (int i = 0; i < 3; ++i) a.frame();
  expectTiled(a.stateJson(), 400, 300, "400x300");
  a.resize(1600, 900);
  for (int i = 0; i < 3; ++i) a.frame();
  expectTiled(a.stateJson(), 1600, 900, "back at 1600x900");
  EXPECT_EQ(a.stateJson()["windows"], before) << "the layout did not come back";
}

TEST_F(StudioHeadless, ASavedLayoutOffScreenIsReplacedByTheTiling) {
  auto o = options("settle\nwait 3\nquit\n");
  o.width = 1600, o.height = 900;
  o.settingsDir = s_dir + "/broken_layout";
  fs::create_directories(o.settingsDir);
  engine::writeFileAtomic(o.settingsDir + "/imgui.ini",
                          "[Window][BEV]\nPos=3000,2000\nSize=500,400\nCollapsed=0\n\n"
                          "[Window][Metrics]\nPos=330,19\nSize=520,558\nCollapsed=0\n\n");
  app::StudioApp a(o);
  ASSERT_GE(runAll(a), 0);
  expectTiled(a.stateJson(), 1600, 900, "after loading a broken imgui.ini");
}

// ---- export = what you see ---------------------------------------------------------------------

TEST_F(StudioHeadless, ExportedBevPanelPixelsEqualTheOnScreenPanel) {
  auto o = options("settle\nquit\n");
  o.session.view.coloring = render::SampleColoring::kScore;  // real scores at this step
  o.session.view.annotations = true;
  o.session.view.bev = {18.0f, 2.0f, 48.0f};
  app::StudioApp a(o);
  ASSERT_GE(runAll(a), 0);
  studio::Session& s = a.session();
  a.commands().push(studio::cmd::SetStep{1});  // an intermediate step, scored
  a.frame();
  a.keepLastFrame(true);
  a.frame();
  const auto screen = a.lastFrame();
  const auto& probes = panels::probes();
  ASSERT_TRUE(probes.count("BEV/canvas"));
  const render::Rect c = probes.at("BEV/canvas");
  // A one-view figure whose BEV rectangle is the canvas's size (figure: 22 px header, 2 px inset).
  const int w = int(c.w) + 4, h = int(c.h) + 22 + 4;
  const std::string png = s_dir + "/bev_export.png";
  a.commands().push(studio::cmd::Export{{studio::ExportRequest::Kind::kPng, png, {"bev"}, 0, w, h}});
  a.frame();
  ASSERT_TRUE(a.waitExports(60));
  a.frame();
  ASSERT_TRUE(s.errors().empty()) << s.errors().front();
  const auto img = render::readPng(png);
  ASSERT_EQ(img.width, w);
  ASSERT_EQ(img.height, h);
  render::figure::FigureOptions fo;
  fo.views = {"bev"};
  fo.width = w, fo.height = h;
  const auto rects = render::figure::layoutFigure(fo, 1, 4.0);
  ASSERT_EQ(rects.size(), 1u);
  const render::Rect r = rects[0].rect;
  ASSERT_FLOAT_EQ(r.w, c.w);
  ASSERT_FLOAT_EQ(r.h, c.h);
  size_t differ = 0, n = 0;
  for (int y = 0; y < int(c.h); ++y)
    for (int x = 0; x < int(c.w); ++x, ++n) {
      const uint8_t* p = &screen.pixels[(size_t(int(c.y) + y) * screen.width + int(c.x) + x) * 3];
      const uint8_t* q = &img.pixels[(size_t(int(r.y) + y) * img.width + int(r.x) + x) * 3];
      int d = 0;
      for (int ch = 0; ch < 3; ++ch) d = std::max(d, std::abs(int(p[ch]) - int(q[ch])));
      differ += d > 8;
    }
  if (differ > n / 1000) {
    render::writePng(s_dir + "/../bev_screen.png", screen);
  }
  EXPECT_LE(differ, n / 1000) << differ << " of " << n << " BEV pixels differ between screen and export";
}

// ---- input that never drops a key --------------------------------------------------------------

TEST_F(StudioHeadless, ScriptedFastTapsMoveThreeScenes) {
  // Three Right taps queued in one frame (shorter than a frame each): every one arrives.
  app::StudioApp a(options("settle\ntaps Right Right Right\nwait 8\nsettle\nquit\n"));
  ASSERT_GE(runAll(a), 0);
  const auto st = a.stateJson();
  EXPECT_EQ(st["script_error"], "") << st.dump(2);
  EXPECT_EQ(st["scene_index"], 3);
}

}  // namespace

// ---- legible at every size ---------------------------------------------------------------------

namespace {
// The share of pixels of `shot` that differ from the golden `name` by more than 48 in a channel
// (the status bar's timings change run to run); TD_UPDATE_GOLDENS=1 (or a missing golden) writes it.
double goldenDifference(const std::string& shot, const std::string& name) {
  const std::string golden = std::string(TD_SOURCE_DIR) + "/tests/panels/golden/" + name;
  if (std::getenv("TD_UPDATE_GOLDENS") || !fs::exists(golden)) {
    fs::copy_file(shot, golden, fs::copy_options::overwrite_existing);
    return -1;
  }
  const auto img = render::readPng(shot), ref = render::readPng(golden);
  if (img.width != ref.width || img.height != ref.height) return 1.0;
  size_t differ = 0;
  for (size_t i = 0; i < img.pixels.size(); i += 3) {
    int d = 0;
    for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(int(img.pixels[i + c]) - int(ref.pixels[i + c])));
    differ += d > 48;
  }
  return double(differ) / double(img.width * img.height);
}

TEST_F(StudioHeadless, GoldenScreenshotsAt1280x720And1600x900And2560x1440) {
  // The default tiling at the three screen sizes the issue names, at an intermediate step with
  // the mouse over the BEV (its read-out shown). The goldens were looked at for overlapping or
  // clipped text when written.
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{1280, 720}, {1600, 900}, {2560, 1440}}) {
    const std::string size = std::to_string(w) + "x" + std::to_string(h);
    const std::string shot = s_dir + "/studio_" + size + ".png";
    auto o = options("settle\nkey Down\nhover BEV/canvas\nwait 3\nscreenshot " + shot + "\nquit\n");
    o.width = w, o.height = h;
    app::StudioApp a(o);
    ASSERT_GE(runAll(a), 0) << size;
    const auto st = a.stateJson();
    EXPECT_EQ(st["script_error"], "") << size;
    EXPECT_TRUE(st["errors"].empty()) << size << ": " << st["errors"].dump();
    expectTiled(st, float(w), float(h), size);
    const double d = goldenDifference(shot, "studio_" + size + ".png");
    if (d >= 0) {
      EXPECT_LT(d, 0.01) << size << ": " << d * 100 << " % of the pixels differ";
    }
  }
}

}  // namespace
