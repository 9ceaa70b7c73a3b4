// PDM score throughput on a realistic scene: 3 lanes + an intersection, 20 tracks (vehicles,
// pedestrians, cones), curved route; each iteration simulates (LQR + bicycle) and scores one
// trajectory. Reported as items_per_second = trajectories scored per second on one core.
#include <benchmark/benchmark.h>

#include <cmath>

#include "engine/core/rng.hpp"
#include "engine/eval/pdm_score.hpp"

using namespace td::engine;
using namespace td::engine::eval;

namespace {

// Lane centre y = 3.5 * i; the road bends left after x = 60 (quarter circle of radius 80 around
// (60, 80)). Lanes and roadblock are polygons sampled along the bend (non-convex roadblock).
std::vector<Vec2> centre(double lateral) {
  std::vector<Vec2> pts;
  for (double x = -60.0; x < 60.0; x += 5.0) pts.emplace_back(x, lateral);
  const double r = 80.0 - lateral;
  for (int k = 0; k <= 18; ++k) {
    const double a = k * (kPi / 2) / 18;
    pts.emplace_back(60.0 + r * std::sin(a), 80.0 - r * std::cos(a));
  }
  return pts;
}

Polygon band(double left, double right) {
  const auto l = centre(left), r = centre(right);
  Polygon p(r.begin(), r.end());
  p.insert(p.end(), l.rbegin(), l.rend());
  return p;
}

PdmScene realisticScene() {
  PdmScene s;
  s.token = "bench";
  s.ego.rearAxle = Pose2(0.0, 0.0, 0.0);
  s.ego.vx = 9.0;
  s.ego.ax = 0.3;
  s.map.drivable.push_back({"rb", DrivableType::Roadblock, band(8.75, -1.75)});
  s.map.drivable.push_back({"junction",
                            DrivableType::Intersection,
                            {Vec2(30, -1.75), Vec2(45, -1.75), Vec2(45, 8.75), Vec2(30, 8.75)}});
  s.map.drivable.push_back({"carpark",
                            DrivableType::CarparkArea,
                            {Vec2(-20, -12), Vec2(10, -12), Vec2(10, -1.75), Vec2(-20, -1.75)}});
  for (int i = 0; i < 3; ++i) {
    const double c = 3.5 * i;
    s.map.lanes.push_back(
        {"lane" + std::to_string(i), false, band(c + 1.75, c - 1.75), centre(c), 13.9});
  }
  s.map.routeLaneIds = {"lane0"};
  s.map.routeCentreline = centre(0.0);
  Rng rng(7);
  for (int i = 0; i < 20; ++i) {
    PdmTrack t;
    t.id = "track" + std::to_string(i);
    const int kind = i % 5;
    t.type = kind == 3   ? ObjectType::Pedestrian
             : kind == 4 ? ObjectType::TrafficCone
                         : ObjectType::Vehicle;
    const double lane = 3.5 * (i % 3);
    const double x0 = -40.0 + 6.0 * i + rng.uniform() * 3.0;
    const double v = t.type == ObjectType::Vehicle      ? 4.0 + 6.0 * rng.uniform()
                     : t.type == ObjectType::Pedestrian ? 1.2
                                                        : 0.0;
    const double len = t.type == ObjectType::Vehicle      ? 4.6
                       : t.type == ObjectType::Pedestrian ? 0.6
                                                          : 0.4;
    const double wid = t.type == ObjectType::Vehicle      ? 1.9
                       : t.type == ObjectType::Pedestrian ? 0.6
                                                          : 0.4;
    const double y0 = t.type == ObjectType::Pedestrian    ? -3.0
                      : t.type == ObjectType::TrafficCone ? 8.0
                                                          : lane;
    for (int f = 0; f < kNumFrames; ++f) {
      BoxState b{x0 + v * f * 0.5, y0, 0.0, len, wid, v, 0.0};
      if (t.type == ObjectType::Pedestrian)
        b = BoxState{x0, y0 + v * f * 0.5, kPi / 2, len, wid, 0.0, v};
      if (i == 19 && f > 6) continue;  // one track leaves the view
      t.frames[f] = b;
    }
    s.tracks.push_back(t);
  }
  return s;
}

std::vector<std::vector<Pose2>> candidateTrajectories() {
  std::vector<std::vector<Pose2>> out;
  for (int k = 0; k < 16; ++k) {
    const double v = 4.0 + 0.5 * k, lat = 0.05 * (k % 5 - 2);
    std::vector<Pose2> p;
    for (int i = 1; i <= 8; ++i) {
      const double t = 0.5 * i;
      p.emplace_back(v * t, lat * t * t, 2.0 * lat * t / std::max(1.0, v));
    }
    out.push_back(p);
  }
  return out;
}

void BM_ScoreTrajectory(benchmark::State& state) {
  const MetricCache cache = buildMetricCache(realisticScene());
  const auto trajs = candidateTrajectories();
  size_t i = 0;
  double sum = 0.0, nc = 0.0, dac = 0.0, ttc = 0.0, ep = 0.0, comfort = 0.0;
  for (auto _ : state) {
    const PdmResult r = scoreTrajectory(cache, trajs[i++ % trajs.size()]);
    sum += r.score;
    nc += r.noAtFaultCollision;
    dac += r.drivableAreaCompliance;
    ttc += r.timeToCollision;
    ep += r.egoProgress;
    comfort += r.comfort;
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(state.iterations());
  const double n = static_cast<double>(state.iterations());
  state.counters["pdms"] = sum / n;
  state.counters["nc"] = nc / n;
  state.counters["dac"] = dac / n;
  state.counters["ttc"] = ttc / n;
  state.counters["ep"] = ep / n;
  state.counters["c"] = comfort / n;
}
BENCHMARK(BM_ScoreTrajectory)->Unit(benchmark::kMicrosecond);

void BM_BuildMetricCache(benchmark::State& state) {
  const PdmScene scene = realisticScene();
  for (auto _ : state) {
    MetricCache c = buildMetricCache(scene);
    benchmark::DoNotOptimize(c.pdmClosed.bestScore);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_BuildMetricCache)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
