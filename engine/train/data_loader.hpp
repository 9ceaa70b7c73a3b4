// Training data: a disk cache of decoded features (so epochs after the first decode no JPEG), and a
// loader that builds batches on worker threads into a bounded prefetch queue in an order fixed by the
// seed alone. Reads only the training-safe TrainingSet API (engine/data/features.hpp).
#pragma once
#include <torch/torch.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "engine/data/features.hpp"
#include "engine/model/config.hpp"
#include "engine/train/augment.hpp"
#include "engine/train/losses.hpp"

namespace td::engine::train {

// One decoded sample in the cached representation. The LiDAR histogram is stored as clipped counts
// (value × 5, exact for the NAVSIM histogram) when possible, else as float16.
struct CachedSample {
  std::string token;
  int camHeight = 0, camWidth = 0;
  std::vector<uint8_t> camera;  // H × W × 3 RGB
  int lidarBins = 0;
  std::vector<float> lidar;     // bins × bins, [x-bin][y-bin]
  EgoSample ego;
};

// The on-disk cache of one dataset split at one preset: DIR/<token>.tdf, written temp + rename, checked
// by magic, version, sizes and token on read (a bad file is decoded again and rewritten).
class FeatureStore {
 public:
  // cacheDir "" disables the disk cache (every get() decodes).
  FeatureStore(data::TrainingSet set, std::string cacheDir);
  size_t size() const { return m_set.size(); }
  const data::TrainingSet& set() const { return m_set; }
  const std::string& cacheDir() const { return m_cacheDir; }
  CachedSample get(size_t i) const;
  // Counters (thread-safe): cache hits and decodes since construction.
  int64_t hits() const { return m_hits.load(); }
  int64_t decodes() const { return m_decodes.load(); }

  // The cache representation of freshly decoded features (what get() returns on a miss too).
  static CachedSample fromFeatures(const data::SceneFeatures& f);
  static std::string serialize(const CachedSample& s);
  // Throws InputError(file, problem) on a malformed buffer.
  static CachedSample deserialize(const std::string& bytes, const std::string& file);

 private:
  data::TrainingSet m_set;
  std::string m_cacheDir;
  mutable std::atomic<int64_t> m_hits{0}, m_decodes{0};
};

struct LoaderOptions {
  int batchSize = 32;
  uint64_t seed = 0;
  int workers = 2;    // 0: build batches on the calling thread
  int prefetch = 4;   // batches built ahead of the consumer (bounded queue)
  bool shuffle = true;
  bool dropLast = true;  // training: only full batches (fixed batch shape, simple step count)
  bool augment = false;
  AugmentConfig augmentation;
  // Data-parallel shard (distributed training): this rank takes every world-th batch of the global
  // order. rank 0 of 1 is the whole epoch.
  int rank = 0, world = 1;
};

// Deterministic epoch order: a Fisher-Yates shuffle driven by Rng(seed, epoch).
std::vector<size_t> epochOrder(size_t n, uint64_t seed, int64_t epoch, bool shuffle);
// The seed of the augmentation draws of the sample at `position` of `epoch`'s order.
uint64_t sampleSeed(uint64_t seed, int64_t epoch, size_t position);

// Collates cached samples into model tensors (CPU, float32): camera /255 (as the planner does), LiDAR,
// status, trajectory [B, T_f, 3] and the Eq. 11 heatmap target built from the (augmented) poses.
TrainBatch collate(const std::vector<CachedSample>& samples, const model::ModelConfig& cfg);

class DataLoader {
 public:
  DataLoader(const FeatureStore& store, const model::ModelConfig& cfg, LoaderOptions opt);
  ~DataLoader();
  DataLoader(const DataLoader&) = delete;
  DataLoader& operator=(const DataLoader&) = delete;

  // Batches this rank sees per epoch.
  int64_t batchesPerEpoch() const;
  // Begins an epoch at batch `firstBatch` (for resuming); stops any epoch in progress.
  void start(int64_t epoch, int64_t firstBatch = 0);
  // The next batch of the epoch in order, false at its end. Rethrows a worker's exception.
  bool next(TrainBatch& out);
  const LoaderOptions& options() const { return m_opt; }

 private:
  TrainBatch build(int64_t batch) const;
  void stopWorkers();
  void workerLoop();

  const FeatureStore& m_store;
  model::ModelConfig m_cfg;
  LoaderOptions m_opt;
  int64_t m_epoch = 0;
  std::vector<size_t> m_order;
  // Worker state, guarded by m_mutex.
  std::mutex m_mutex;
  std::condition_variable m_cv;
  std::vector<std::thread> m_threads;
  std::map<int64_t, TrainBatch> m_ready;
  int64_t m_nextToClaim = 0, m_nextToConsume = 0, m_end = 0;
  bool m_stop = false;
  std::exception_ptr m_error;
};

}  // namespace td::engine::train
