// Figure export speed: a 2048x1024 panel-grid (cameras, BEV, attention, heatmap, filmstrip) of the
// fixed tiny scene rendered off screen (OSMesa) to RGB; the model runs once outside the timing.
// Run: ./bench_figure --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "engine/model/config.hpp"
#include "renderers/figure/figure_render.hpp"
#include "tests/renderers/views/view_test_scene.hpp"

namespace {
using namespace td::render;
namespace rt = td::engine::runtime;

void runFigure(benchmark::State& state, const std::string& modelConfig,
               std::vector<std::string> views, int runsN) {
  const auto cfg = td::engine::model::loadModelConfig(modelConfig);
  const auto scene = testscene::testScene(cfg);
  auto planner = rt::Planner::fromConfig(cfg, 7);
  rt::PlanRequest req;
  req.k = 10;
  req.seed = 3;
  req.captureAttention = true;
  std::vector<figure::ModelRun> runs;
  for (int i = 0; i < runsN; ++i)
    runs.push_back(td::studio::runModel(*planner, "run" + std::to_string(i), scene, req));
  figure::FigureOptions o;
  o.views = std::move(views);
  o.width = 2048;
  o.height = 1024;
  imgui::OffscreenImGui r(o.width, o.height);
  for (auto _ : state) {
    auto img = figure::renderFigure(r, o, scene, runs);
    benchmark::DoNotOptimize(img.pixels.data());
  }
}
void BM_PanelGrid2048Tiny(benchmark::State& s) {
  runFigure(s, "tiny", {"panel-grid"}, 1);
}
void BM_Compare2Ckpt2048Small(benchmark::State& s) {
  runFigure(s, "small", {"cameras", "bev"}, 2);
}
void BM_PanelGrid2048Small(benchmark::State& s) {
  runFigure(s, "small", {"panel-grid"}, 1);
}
}  // namespace

BENCHMARK(BM_PanelGrid2048Tiny)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PanelGrid2048Small)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Compare2Ckpt2048Small)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
