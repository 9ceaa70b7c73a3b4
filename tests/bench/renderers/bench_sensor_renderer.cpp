// Sensor renderer throughput: three front cameras (L0, F0, R0) per frame at the `small` (stitched
// 512x128) and `paper` (stitched 1024x256) scale, on a street of 40 boxes, 200 polygons, 100 lines.
#include <benchmark/benchmark.h>

#include <cmath>

#include "renderers/sensor/sensor_renderer.hpp"
#include "tests/renderers/sensor_test_scenes.hpp"

namespace {

using namespace td::engine::world;

// Each camera renders a third of the stitched width (171/170/171 or 341/342/341 columns) with a
// 60 deg horizontal field of view; the side cameras are yawed +-55 deg.
std::vector<CameraModel> threeCameras(int stitchedW, int h) {
  std::vector<CameraModel> cams;
  const int widths[3] = {stitchedW / 3 + (stitchedW % 3 > 0),
                         stitchedW - 2 * (stitchedW / 3 + (stitchedW % 3 > 0)),
                         stitchedW / 3 + (stitchedW % 3 > 0)};
  const double yaws[3] = {55.0, 0.0, -55.0};
  const char* names[3] = {"CAM_L0", "CAM_F0", "CAM_R0"};
  for (int i = 0; i < 3; ++i) {
    const int w = widths[i];
    const double f = 0.5 * w / std::tan(30.0 * M_PI / 180.0);
    CameraModel c = td::render::test::levelCamera(w, h, f, f, 0.5 * w - 0.5, 0.5 * h - 0.5, 1.6,
                                                  yaws[i] * M_PI / 180.0, 0.02);
    c.name = names[i];
    cams.push_back(c);
  }
  return cams;
}

void runFrames(benchmark::State& state, int stitchedW, int h) {
  auto renderer = td::render::makeOsmesaCameraRenderer();
  WorldSnapshot world = td::render::test::busyStreet(42);
  const auto cams = threeCameras(stitchedW, h);
  int frame = 0;
  for (auto _ : state) {
    // The ego drives and the vehicles move each frame (dynamic upload); the street stays static.
    const td::engine::Pose2 ego(0.5 * frame, 0.0, 0.0);
    for (size_t i = 0; i < 24; ++i) world.boxes[i].pose.x += 0.3;
    for (const auto& cam : cams) benchmark::DoNotOptimize(renderer->render(world, ego, cam));
    ++frame;
  }
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["static_uploads"] =
      static_cast<double>(td::render::sensorStaticUploads(*renderer));
}

void BM_SensorThreeCamsSmall(benchmark::State& s) {
  runFrames(s, 512, 128);
}
void BM_SensorThreeCamsPaper(benchmark::State& s) {
  runFrames(s, 1024, 256);
}

// First frame of a new snapshot: triangulation + upload of the static street included.
void BM_SensorStaticRebuildSmall(benchmark::State& state) {
  auto renderer = td::render::makeOsmesaCameraRenderer();
  WorldSnapshot world = td::render::test::busyStreet(42);
  const auto cams = threeCameras(512, 128);
  for (auto _ : state) {
    world.lines[0].width += 1e-6;  // any static change invalidates the cache
    for (const auto& cam : cams) benchmark::DoNotOptimize(renderer->render(world, {0, 0, 0}, cam));
  }
}

}  // namespace

BENCHMARK(BM_SensorThreeCamsSmall)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SensorThreeCamsPaper)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SensorStaticRebuildSmall)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
