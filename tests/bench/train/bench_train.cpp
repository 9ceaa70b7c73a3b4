// Training throughput: optimiser steps of the real Trainer (cached features, AdamW, clipping, logging)
// at the `small` preset, batch 32, 2 (and 1) intra-op threads; reports samples/s over the timed steps (the
// first pass, which decodes and caches the features, is not timed). Dataset: $TD_BENCH_TRAIN_DATA (a
// `trajdiff gen --config small` folder) or a generated one (engine/world logs, checkerboard cameras).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>

#include "engine/model/config.hpp"
#include "engine/train/trainer.hpp"
#include "tests/engine/train/tiny_dataset.hpp"

using namespace td::engine;
namespace fs = std::filesystem;

namespace {
void trainSmall(benchmark::State& state, const std::string& variant) {
  const char* env = std::getenv("TD_BENCH_TRAIN_DATA");
  const std::string data = env ? env : td::test::generatedDataset("small", 3, 20.0);
  const int steps = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  for (auto _ : state) {
    const std::string out = std::string(TD_BINARY_DIR) + "/bench_out/train_" + variant;
    fs::remove_all(out);
    train::TrainOptions o;
    o.dataDir = data;
    o.outDir = out;
    o.model = model::loadModelConfig("small");
    o.model.variant = variant;
    o.cacheDir = std::string(TD_BINARY_DIR) + "/bench_out/cache_small";
    o.batchSize = 32;
    o.threads = threads;
    o.workers = 1;
    o.valSplit = "none";
    o.progress = false;
    o.epochs = 1000;
    o.maxSteps = 1;
    {  // warm-up: fills the feature cache, first allocations
      train::Trainer warm(o);
      warm.run();
    }
    fs::remove_all(out);
    o.maxSteps = steps;
    train::Trainer t(o);
    const auto s = t.run();
    state.SetIterationTime(double(steps * o.batchSize) / s.samplesPerSecond);
    state.counters["samples_per_s"] = s.samplesPerSecond;
    state.counters["final_loss"] = s.lastLoss;
  }
}
}  // namespace

// Args: timed steps, intra-op threads (the brief's figure is 2 threads; 1 shows the OpenMP cost on a busy machine).
BENCHMARK_CAPTURE(trainSmall, trajdiff, std::string("trajdiff"))
    ->Args({8, 2})->Args({8, 1})->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);
BENCHMARK_CAPTURE(trainSmall, ego_mlp, std::string("ego_mlp"))
    ->Args({50, 2})->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);

BENCHMARK_MAIN();
