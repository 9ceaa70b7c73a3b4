// Generator throughput: frames/s of the full per-frame pipeline (simulation, 3 OSMesa camera renders,
// LiDAR ray-cast, JPEG/bin writes) at the small and paper presets, the simulation alone over the
// scenario mix, and the LiDAR alone.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "engine/data/sensor_preset.hpp"
#include "engine/world/log_generator.hpp"
#include "engine/world/sensors.hpp"
#include "renderers/sensor/sensor_renderer.hpp"

namespace fs = std::filesystem;
using namespace td::engine;

static void runGen(benchmark::State& state, const char* preset) {
  auto renderer = td::render::makeOsmesaCameraRenderer();
  world::GenerateOptions opt;
  opt.preset = data::sensorPreset(preset);
  opt.world.duration = 10;
  opt.renderer = renderer.get();
  const std::string dir = (fs::temp_directory_path() / "td_bench_world").string();
  int64_t frames = 0;
  int i = 0;
  for (auto _ : state) {
    fs::remove_all(dir);
    const auto s = world::generateLog(dir, "log_0000", world::logSeed(3, i++), opt);
    frames += s.frames;
  }
  fs::remove_all(dir);
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
static void BM_GenerateSmall(benchmark::State& s) { runGen(s, "small"); }
static void BM_GeneratePaper(benchmark::State& s) { runGen(s, "paper"); }
BENCHMARK(BM_GenerateSmall)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_GeneratePaper)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

static void BM_SimulateOnly(benchmark::State& state) {
  world::WorldParams p;
  p.duration = 20;
  int64_t frames = 0;
  uint64_t seed = 1;
  for (auto _ : state) {
    // The generator's scenario mix (world v2: lights, cut-ins, gap acceptance, overtakes).
    Rng pick(seed);
    frames += static_cast<int64_t>(world::simulateLog(p, world::drawScenario(pick), seed, "b").log.frames.size());
    ++seed;
  }
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimulateOnly)->Unit(benchmark::kMillisecond);

static void BM_LidarPaper(benchmark::State& state) {
  const auto sim = world::simulateLog(world::WorldParams{}, world::Scenario::kPedestrian, 5, "b");
  const auto snap = sim.snapshot(10);
  const auto cfg = world::LidarConfig::fromPreset(data::sensorPreset("paper"));
  for (auto _ : state) benchmark::DoNotOptimize(world::castLidar(snap, sim.log.frames[10].ego.pose, cfg));
  state.SetItemsProcessed(state.iterations() * cfg.beams * cfg.azimuthSteps);
}
BENCHMARK(BM_LidarPaper)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
