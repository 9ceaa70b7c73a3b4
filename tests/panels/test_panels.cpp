// Panel logic without a window: hand-computed denoising statistics, scene filter/sort, plot legends,
// the training-log reader, script and settings parsing, the grid layout, the render cache, the file
// browser and the input queue (a real ImGui context, no GL). The whole studio driven headless on
// OSMesa is in test_studio_headless.cpp.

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

namespace fs = std::filesystem;
using namespace td;

namespace {

// A trace of 2 samples, 1 pose, 2 steps: sample 0 moves (0,0) -> (3,4) -> (3,4); sample 1 sits at
// (6,8) -> (6,8) -> (3,4).
engine::diffusion::StepTrace tinyTrace() {
  engine::diffusion::StepTrace t;
  t.numSteps = 2, t.numSamples = 2, t.numPoses = 1;
  t.xt = {0, 0, 0, 6, 8, 0,   // entry 0
          3, 4, 0, 6, 8, 0,   // entry 1
          3, 4, 0, 3, 4, 0};  // entry 2
  t.x0 = t.xt;
  t.timesteps = {10, 0};
  return t;
}

TEST(SceneOrder, ScoreColumnHeadersAreShort) {
  // Short enough for the narrowest column (1280x720); the checkpoint's name is the tooltip.
  EXPECT_EQ(panels::scoreColumnLabel(0, 1), "PDMS");
  EXPECT_EQ(panels::scoreColumnLabel(0, 2), "PDMS A");
  EXPECT_EQ(panels::scoreColumnLabel(1, 2), "PDMS B");
  EXPECT_EQ(panels::scoreColumnLabel(26, 30), "PDMS 27");
}

TEST(Plot, LegendStaysOffTheAxesAtEveryWidth) {
  // The training curves' four series at the widths a floating panel takes: the legend's box lies
  // inside the plot and never over the axes (issue 19: it sat inside the axes, over the data).
  ImGuiContext* ctx = ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.Fonts->AddFontDefault();
  io.Fonts->Build();
  io.DisplaySize = {800, 600};
  io.IniFilename = nullptr;
  ImGui::NewFrame();
  std::vector<panels::PlotSeries> series(4);
  const char* labels[4] = {"loss (train)", "heatmap loss", "PDMS (val)", "EP (val)"};
  for (int i = 0; i < 4; ++i) {
    series[size_t(i)].label = labels[i];
    series[size_t(i)].axis = i >= 2;
    series[size_t(i)].points = {{0, 1.0 + i}, {100, 0.5 + i}};
  }
  panels::PlotOptions opt;
  opt.title = "training curves";
  opt.yLabel[0] = "loss", opt.yLabel[1] = "PDMS";
  const render::Style st;
  for (float w : {180.0f, 260.0f, 420.0f, 700.0f, 1200.0f}) {
    const render::Rect r{10, 20, w, 260};
    const auto L = panels::plotLayout(r, series, opt, st);
    ASSERT_GT(L.legend.w, 0) << w;
    const auto& a = L.axes;
    const auto& g = L.legend;
    const bool apart = g.x + g.w <= a.x || a.x + a.w <= g.x || g.y + g.h <= a.y || a.y + a.h <= g.y;
    EXPECT_TRUE(apart) << "width " << w << ": legend " << g.x << "," << g.y << " " << g.w << "x"
                       << g.h << " over the axes " << a.x << "," << a.y << " " << a.w << "x" << a.h;
    EXPECT_GE(g.x, r.x) << w;
    EXPECT_LE(g.x + g.w, r.x + r.w + 0.5f) << w;
    EXPECT_GT(a.h, 40) << w;  // the axes keep most of the height
  }
  // Wide: one column beside the axes; narrow: rows above them.
  EXPECT_TRUE(panels::plotLayout({0, 0, 1200, 260}, series, opt, st).legendBeside);
  EXPECT_FALSE(panels::plotLayout({0, 0, 200, 260}, series, opt, st).legendBeside);
  ImGui::EndFrame();
  ImGui::DestroyContext(ctx);
}

TEST(StepStats, HandComputed) {
  const auto st = panels::stepStats(tinyTrace());
  ASSERT_EQ(st.meanMove.size(), 2u);
  ASSERT_EQ(st.spread.size(), 3u);
  EXPECT_FLOAT_EQ(st.meanMove[0], 2.5f);  // (5 + 0) / 2
  EXPECT_FLOAT_EQ(st.maxMove[0], 5.0f);
  EXPECT_FLOAT_EQ(st.meanMove[1], 2.5f);  // (0 + 5) / 2
  EXPECT_FLOAT_EQ(st.spread[0], 10.0f);   // |(6,8) - (0,0)|
  EXPECT_FLOAT_EQ(st.spread[1], 5.0f);    // |(6,8) - (3,4)|
  EXPECT_FLOAT_EQ(st.spread[2], 0.0f);
}

TEST(StepStats, NearestSample) {
  const auto layer = render::traceLayer(tinyTrace(), 0);
  EXPECT_EQ(panels::nearestSample(layer, 5.5f, 8.0f, 1.5f), 1);
  EXPECT_EQ(panels::nearestSample(layer, 0.5f, 0.0f, 1.5f), 0);
  EXPECT_EQ(panels::nearestSample(layer, 20.0f, 20.0f, 1.5f), -1);
}

studio::SceneRow row(const std::string& token, const std::string& type, double a, double b,
                  double dac = 1) {
  studio::SceneRow r;
  r.token = token;
  r.log = "log";
  r.scenario = type;
  r.splits = {token == "c" ? "val" : "train"};
  r.evals.resize(2);
  r.evals[0].done = a >= 0;
  r.evals[0].scores.score = a;
  r.evals[0].scores.nc = 1;
  r.evals[0].scores.dac = dac;
  r.evals[0].scores.ddc = r.evals[0].scores.ttc = 1;
  r.evals[1].done = b >= 0;
  r.evals[1].scores.score = b;
  return r;
}

TEST(SceneOrder, FilterAndSort) {
  const std::vector<studio::SceneRow> rows = {row("a", "turn", 0.9, 0.5), row("b", "straight", 0.2, 0.8, 0),
                                           row("c", "turn", 0.5, 0.45), row("d", "turn", -1, -1)};
  panels::SceneFilter f;
  EXPECT_EQ(panels::sceneOrder(rows, f), (std::vector<int>{0, 1, 2, 3}));
  f.sort = 1;  // score of A ascending, unscored last
  EXPECT_EQ(panels::sceneOrder(rows, f), (std::vector<int>{1, 2, 0, 3}));
  f.sort = 2;  // B - A: a -0.4, c -0.05, b +0.6: regressions first
  EXPECT_EQ(panels::sceneOrder(rows, f), (std::vector<int>{0, 2, 1, 3}));
  f.sort = 0;
  f.scenario = "turn";
  EXPECT_EQ(panels::sceneOrder(rows, f), (std::vector<int>{0, 2, 3}));
  f.scenario.clear();
  f.failure = 2;  // DAC = 0
  EXPECT_EQ(panels::sceneOrder(rows, f), (std::vector<int>{1}));
  f.failure = 0;
  f.split = 2;  // val
  EXPECT_EQ(panels::sceneOrder(rows, f), (std::vector<int>{2}));
  f.split = 0;
  f.search = "B";
  EXPECT_EQ(panels::sceneOrder(rows, f), (std::vector<int>{1}));
  EXPECT_EQ(panels::failedSubScores(rows[1].evals[0].scores), "DAC");
}

TEST(TrainingLog, ParsesSeriesAndNamesBadLines) {
  const auto run = studio::parseTrainingLog(
      "{\"step\": 1, \"loss\": 2.5, \"lr\": 0.001}\n\n{\"step\": 2, \"loss\": 2.0, \"tag\": \"x\"}\n"
      "{\"step\": 2, \"val_loss\": 1.5}\n",
      "train.jsonl");
  ASSERT_EQ(run.series.at("loss").size(), 2u);
  EXPECT_DOUBLE_EQ(run.series.at("loss")[1].second, 2.0);
  EXPECT_DOUBLE_EQ(run.series.at("val_loss")[0].first, 2.0);
  EXPECT_EQ(run.series.count("tag"), 0u);
  try {
    studio::parseTrainingLog("{\"step\": 1}\n{\"loss\": 1}\n", "r.jsonl");
    FAIL();
  } catch (const engine::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("r.jsonl: line 2"), std::string::npos) << e.what();
  }
}

TEST(Script, ParseErrorsNameTheLine) {
  EXPECT_EQ(app::ScriptDriver::parse("key Left\n# c\nclick Scene browser/scene1\ndrag 0.5 T/step\n",
                                     "s.txt")
                .commands()
                .size(),
            3u);
  try {
    app::ScriptDriver::parse("wait 2\nfly away\n", "s.txt");
    FAIL();
  } catch (const engine::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("s.txt: line 2: unknown command 'fly'"), std::string::npos);
  }
  EXPECT_THROW(app::ScriptDriver::parse("key Banana\n", "s.txt"), engine::InputError);
  EXPECT_THROW(app::ScriptDriver::parse("drag 2 X/y\n", "s.txt"), engine::InputError);
}

TEST(Settings, RoundTripAndBadFile) {
  const fs::path dir = fs::temp_directory_path() / "td_studio_settings_test";
  fs::remove_all(dir);
  app::StudioSettings s;
  s.dataDir = "/d";
  s.checkpoints = {"a.pt"};
  s.params.k = 7;
  s.params.eta = 0.5;
  s.params.noiseScale = 0.3;
  s.params.precision = "bf16";
  s.panelsOpen["BEV"] = false;
  s.windowWidth = 800;
  app::saveSettings(dir.string(), s);
  const auto r = app::loadSettings(dir.string());
  EXPECT_EQ(r.dataDir, "/d");
  EXPECT_EQ(r.params.k, 7);
  EXPECT_DOUBLE_EQ(r.params.eta, 0.5);
  EXPECT_DOUBLE_EQ(r.params.noiseScale, 0.3);
  EXPECT_EQ(r.params.precision, "bf16");
  EXPECT_FALSE(r.panelsOpen.at("BEV"));
  EXPECT_EQ(r.windowWidth, 800);
  engine::writeFileAtomic((dir / "studio.json").string(), "{\"params\": {\"k\": 0}}");
  EXPECT_THROW(app::loadSettings(dir.string()), engine::InputError);
  engine::writeFileAtomic((dir / "studio.json").string(), "{\"params\": {\"noise_scale\": -0.5}}");
  EXPECT_THROW(app::loadSettings(dir.string()), engine::InputError);
  engine::writeFileAtomic((dir / "studio.json").string(), "{\"params\": {\"precision\": \"fp8\"}}");
  try {
    app::loadSettings(dir.string());
    FAIL();
  } catch (const engine::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("params.precision"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}


TEST(Layout, GridTilesTheWorkAreaAt1600x900) {
  // Menu bar 19 px, status bar 23 px: the work area is y 19..877 (858 px). Columns 330 | 520 |
  // 750; rows split at 19 + round(0.65 * 858) = 577, cameras/heatmaps at 19 + round(0.47 * 558).
  const auto L = panels::defaultLayout({1600, 900}, 19, 23);
  const auto& bev = L.at("BEV");
  EXPECT_FLOAT_EQ(bev.x, 330);
  EXPECT_FLOAT_EQ(bev.y, 19);
  EXPECT_FLOAT_EQ(bev.w, 520);
  EXPECT_FLOAT_EQ(bev.h, 558);
  EXPECT_FLOAT_EQ(L.at("Cameras").x, 850);
  EXPECT_FLOAT_EQ(L.at("Cameras").w, 750);
  EXPECT_FLOAT_EQ(L.at("Cameras").h, 262);
  EXPECT_FLOAT_EQ(L.at("Heatmaps").y, 281);
  EXPECT_FLOAT_EQ(L.at("Denoising timeline").y + L.at("Denoising timeline").h, 877);
  const auto& ex = L.at("Export");
  EXPECT_FLOAT_EQ(ex.x, 580 + 3 * 28);  // (1600 - 440) / 2, cascaded 3 steps
  EXPECT_FLOAT_EQ(ex.y, 19 + 309 + 3 * 28);  // 19 + (858 - 240) / 2
  for (const ImVec2 size : {ImVec2(1600, 900), ImVec2(1280, 720), ImVec2(1024, 640)}) {
    const auto G = panels::defaultLayout(size, 19, 23);
    const std::vector<std::string> grid = {"Scene browser", "Metrics", "BEV", "Attention",
                                           "Cameras", "Heatmaps", "Denoising timeline"};
    double area = 0;
    for (size_t i = 0; i < grid.size(); ++i) {
      const auto& a = G.at(grid[i]);
      area += double(a.w) * a.h;
      for (size_t j = i + 1; j < grid.size(); ++j)
        EXPECT_FALSE(overlaps(a, G.at(grid[j]))) << grid[i] << " / " << grid[j] << " at " << size.x;
    }
    EXPECT_DOUBLE_EQ(area, double(size.x) * (size.y - 19 - 23)) << "the grid leaves gaps";
    for (const auto& [name, r] : G) {
      EXPECT_GE(r.x, 0) << name;
      EXPECT_GE(r.y, 19) << name;
      EXPECT_LE(r.x + r.w, size.x) << name;
      EXPECT_LE(r.y + r.h, size.y - 23) << name;
    }
  }
}

TEST(RenderCache, TextureShowsTheContentUprightAndEvictsLeastRecentlyUsed) {
  // A 40x20 canvas at (10, 5) of a 64x32 frame: left half red, right half blue, a green 4x4 square
  // in its top-left corner. Drawn through the cache it must land on the same pixels, upright.
  render::imgui::OffscreenImGui off(64, 32);
  panels::RenderCache cache(2, size_t(40) * 20 * 4 * 2);
  const render::Rect r{10, 5, 40, 20};
  auto paint = [](ImDrawList& dl, const render::Rect& q) {
    dl.AddRectFilled(q.min(), {q.x + 20, q.y + 20}, IM_COL32(255, 0, 0, 255));
    dl.AddRectFilled({q.x + 20, q.y}, q.max(), IM_COL32(0, 0, 255, 255));
    dl.AddRectFilled(q.min(), {q.x + 4, q.y + 4}, IM_COL32(0, 255, 0, 255));
  };
  auto frame = [&](const std::string& key) {
    return off.render(64, 32, [&](ImDrawList& dl) { cache.draw(dl, r, key, paint); });
  };
  const auto first = frame("a");
  const auto again = frame("a");
  EXPECT_EQ(cache.misses(), 1u);
  EXPECT_EQ(cache.hits(), 1u);
  auto px = [](const render::Image8& im, int x, int y) {
    const size_t i = (size_t(y) * im.width + x) * 3;
    return std::array<int, 3>{im.pixels[i], im.pixels[i + 1], im.pixels[i + 2]};
  };
  for (const auto* im : {&first, &again}) {
    EXPECT_EQ(px(*im, 11, 6), (std::array<int, 3>{0, 255, 0}));    // green corner, top-left
    EXPECT_EQ(px(*im, 20, 20), (std::array<int, 3>{255, 0, 0}));   // red half
    EXPECT_EQ(px(*im, 45, 6), (std::array<int, 3>{0, 0, 255}));    // blue half, top row
    EXPECT_EQ(px(*im, 45, 24), (std::array<int, 3>{0, 0, 255}));   // bottom row
    EXPECT_EQ(px(*im, 5, 2), (std::array<int, 3>{0, 0, 0}));       // outside the canvas
    EXPECT_EQ(px(*im, 55, 28), (std::array<int, 3>{0, 0, 0}));
  }
  panels::RenderCache::setEnabled(false);
  const auto direct = frame("a");
  panels::RenderCache::setEnabled(true);
  EXPECT_EQ(direct.pixels, first.pixels);
  EXPECT_EQ(cache.hits() + cache.misses(), 2u);  // disabled: not counted
  frame("b");
  frame("a");  // a is now the most recent, b the least
  frame("c");  // over capacity (2 entries, 2 textures' bytes): b goes
  EXPECT_EQ(cache.size(), 2u);
  EXPECT_EQ(cache.bytes(), size_t(40) * 20 * 4 * 2);
  const size_t misses = cache.misses();
  frame("a");
  EXPECT_EQ(cache.misses(), misses);  // still cached
  frame("b");
  EXPECT_EQ(cache.misses(), misses + 1);  // evicted before
  off.makeCurrent();
  cache.clear();  // textures of the off-screen context, freed while it is current
  EXPECT_EQ(cache.bytes(), 0u);
}

TEST(FileBrowser, ListsFoldersThenMatchingFilesSorted) {
  const fs::path dir = fs::temp_directory_path() / ("td_browser_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "zeta");
  fs::create_directories(dir / "alpha");
  fs::create_directories(dir / ".hidden");
  for (const char* f : {"b.ckpt", "a.ckpt", "notes.txt", ".x.ckpt"}) std::ofstream(dir / f) << "x";
  std::string error;
  const auto e = panels::listDirectory(dir.string(), {".ckpt", ".pt"}, error);
  EXPECT_EQ(error, "");
  ASSERT_EQ(e.size(), 4u);
  EXPECT_EQ(e[0].name, "alpha");
  EXPECT_TRUE(e[0].folder);
  EXPECT_EQ(e[1].name, "zeta");
  EXPECT_EQ(e[2].name, "a.ckpt");
  EXPECT_FALSE(e[2].folder);
  EXPECT_EQ(e[3].name, "b.ckpt");
  EXPECT_EQ(panels::listDirectory(dir.string(), {}, error).size(), 5u);
  EXPECT_TRUE(panels::listDirectory((dir / "nope").string(), {}, error).empty());
  EXPECT_NE(error.find("nope"), std::string::npos);
  fs::remove_all(dir);
}

TEST(InputQueue, TapsShorterThanAFrameAreAllReceivedInOrder) {
  // A real ImGui context (no GL: the font atlas is built on the CPU), a focused text field, and a
  // burst of events queued between two frames as GLFW's callbacks would: "ab", Backspace, "c",
  // three Right taps and Ctrl+Q.
  ImGuiContext* ctx = ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;
  io.DisplaySize = {400, 300};
  io.DeltaTime = 1.0f / 60.0f;
  unsigned char* px;
  int fw, fh;
  io.Fonts->GetTexDataAsRGBA32(&px, &fw, &fh);
  app::setGlfwKeyMap(io);
  app::InputQueue q;
  char text[32] = "";
  int rights = 0, ctrlQ = 0;
  for (int frame = 0; frame < 20; ++frame) {
    if (frame == 2) {  // the field has the keyboard now: the burst, between two frames
      q.pushChar('a');
      q.pushChar('b');
      q.pushKey(app::keyCode("Backspace"), true, 0);
      q.pushKey(app::keyCode("Backspace"), false, 0);
      q.pushChar('c');
      for (int i = 0; i < 3; ++i) {
        q.pushKey(app::keyCode("Right"), true, 0);
        q.pushKey(app::keyCode("Right"), false, 0);
      }
      q.pushKey(341 /* GLFW_KEY_LEFT_CONTROL */, true, 2);
      q.pushKey(app::keyCode("q"), true, 2 /* GLFW_MOD_CONTROL */);
      q.pushKey(app::keyCode("q"), false, 2);
      q.pushKey(341, false, 0);
    }
    for (const auto& e : q.deliver(io)) {
      if (e.type != app::InputEvent::Type::kKey || !e.down) continue;
      rights += e.key == app::keyCode("Right");
      ctrlQ += e.key == app::keyCode("q") && (e.mods & 2);
    }
    ImGui::NewFrame();
    ImGui::Begin("w");
    if (frame == 0) ImGui::SetKeyboardFocusHere();
    ImGui::InputText("##t", text, sizeof text);
    ImGui::End();
    ImGui::Render();
  }
  EXPECT_EQ(q.pending(), 0u);
  EXPECT_STREQ(text, "ac");  // a, b, Backspace, c: in order, none lost
  EXPECT_EQ(rights, 3);
  EXPECT_EQ(ctrlQ, 1);
  ImGui::DestroyContext(ctx);
}

}  // namespace
