// Feature cache and the threaded, deterministic batch loader.
#include "engine/train/data_loader.hpp"

#include <c10/util/Half.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/core/log.hpp"
#include "engine/core/rng.hpp"
#include "engine/train/heatmap_target.hpp"

namespace td::engine::train {
namespace fs = std::filesystem;

namespace {
constexpr char kMagic[4] = {'T', 'D', 'F', 'C'};
constexpr uint32_t kVersion = 1;
constexpr uint8_t kLidarCounts = 0, kLidarHalf = 1;
constexpr size_t kPoseDoubles = (data::kHistoryFrames + data::kTargetPoses) * 3 + data::kTargetPoses;

struct Writer {
  std::string out;
  template <class T>
  void put(const T& v) {
    out.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void bytes(const void* p, size_t n) { out.append(static_cast<const char*>(p), n); }
};
struct Reader {
  const std::string& in;
  const std::string& file;
  size_t pos = 0;
  void need(size_t n) const {
    if (pos + n > in.size()) throw InputError(file, "truncated feature-cache file");
  }
  template <class T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, in.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  void bytes(void* p, size_t n) {
    need(n);
    std::memcpy(p, in.data() + pos, n);
    pos += n;
  }
};

bool lidarIsCounts(const std::vector<float>& v) {
  for (float x : v) {
    const float c = x * 5.0f;
    if (!(c >= 0.0f && c <= 255.0f) || static_cast<float>(std::lround(c)) / 5.0f != x) return false;
  }
  return true;
}

// A file name that is safe for any token.
std::string fileNameOf(const std::string& token) {
  std::string s;
  for (char c : token) s += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') ? c : '_';
  return s + ".tdf";
}

uint64_t mix(uint64_t a, uint64_t b) {
  uint64_t z = a ^ (b + 0x9e3779b97f4a7c15ULL + (a << 6) + (a >> 2));
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
}  // namespace

FeatureStore::FeatureStore(data::TrainingSet set, std::string cacheDir)
    : m_set(std::move(set)), m_cacheDir(std::move(cacheDir)) {
  if (!m_cacheDir.empty()) {
    std::error_code ec;
    fs::create_directories(m_cacheDir, ec);
    if (ec) throw InputError(m_cacheDir, "cannot create the feature-cache folder: " + ec.message());
  }
}

CachedSample FeatureStore::fromFeatures(const data::SceneFeatures& f) {
  CachedSample s;
  s.token = f.token;
  s.camHeight = f.camera.height, s.camWidth = f.camera.width;
  s.camera = f.camera.rgb;
  s.lidarBins = f.lidar.bins;
  s.lidar = f.lidar.data;
  if (!lidarIsCounts(s.lidar))  // keep exactly what a cache read gives back
    for (auto& x : s.lidar) x = static_cast<float>(c10::Half(x));
  s.ego.history = f.history;
  s.ego.target = f.target;
  s.ego.targetSpeeds = f.targetSpeeds;
  s.ego.status = f.status;
  return s;
}

std::string FeatureStore::serialize(const CachedSample& s) {
  Writer w;
  w.bytes(kMagic, 4);
  w.put(kVersion);
  w.put(uint32_t(s.token.size()));
  w.bytes(s.token.data(), s.token.size());
  w.put(int32_t(s.camHeight));
  w.put(int32_t(s.camWidth));
  w.put(int32_t(s.lidarBins));
  const bool counts = lidarIsCounts(s.lidar);
  w.put(counts ? kLidarCounts : kLidarHalf);
  for (float v : s.ego.status) w.put(v);
  for (const auto& p : s.ego.history) w.put(p.x), w.put(p.y), w.put(p.heading);
  for (const auto& p : s.ego.target) w.put(p.x), w.put(p.y), w.put(p.heading);
  for (double v : s.ego.targetSpeeds) w.put(v);
  w.bytes(s.camera.data(), s.camera.size());
  if (counts) {
    for (float x : s.lidar) w.put(static_cast<uint8_t>(std::lround(x * 5.0f)));
  } else {
    for (float x : s.lidar) w.put(c10::Half(x).x);
  }
  return w.out;
}

CachedSample FeatureStore::deserialize(const std::string& bytes, const std::string& file) {
  Reader r{bytes, file};
  char magic[4];
  r.bytes(magic, 4);
  if (std::memcmp(magic, kMagic, 4) != 0) throw InputError(file, "not a feature-cache file (bad magic)");
  if (r.get<uint32_t>() != kVersion) throw InputError(file, "feature-cache file of another version");
  CachedSample s;
  const uint32_t n = r.get<uint32_t>();
  if (n > 4096) throw InputError(file, "feature-cache token too long");
  s.token.resize(n);
  r.bytes(s.token.data(), n);
  s.camHeight = r.get<int32_t>(), s.camWidth = r.get<int32_t>(), s.lidarBins = r.get<int32_t>();
  const uint8_t fmt = r.get<uint8_t>();
  if (s.camHeight <= 0 || s.camWidth <= 0 || s.lidarBins <= 0 || s.camHeight > 8192 || s.camWidth > 8192 ||
      s.lidarBins > 8192 || (fmt != kLidarCounts && fmt != kLidarHalf))
    throw InputError(file, "feature-cache header is invalid");
  const size_t camBytes = size_t(s.camHeight) * s.camWidth * 3, lidarN = size_t(s.lidarBins) * s.lidarBins;
  const size_t expect = r.pos + 8 * sizeof(float) + kPoseDoubles * sizeof(double) + camBytes +
                        lidarN * (fmt == kLidarCounts ? 1 : 2);
  if (bytes.size() != expect)
    throw InputError(file, "feature-cache file has " + std::to_string(bytes.size()) + " bytes, expected " +
                               std::to_string(expect));
  for (auto& v : s.ego.status) v = r.get<float>();
  for (auto& p : s.ego.history) p.x = r.get<double>(), p.y = r.get<double>(), p.heading = r.get<double>();
  for (auto& p : s.ego.target) p.x = r.get<double>(), p.y = r.get<double>(), p.heading = r.get<double>();
  for (auto& v : s.ego.targetSpeeds) v = r.get<double>();
  s.camera.resize(camBytes);
  r.bytes(s.camera.data(), camBytes);
  s.lidar.resize(lidarN);
  if (fmt == kLidarCounts) {
    for (auto& x : s.lidar) x = static_cast<float>(r.get<uint8_t>()) / 5.0f;
  } else {
    for (auto& x : s.lidar) {
      c10::Half h;
      h.x = r.get<uint16_t>();
      x = static_cast<float>(h);
    }
  }
  return s;
}

CachedSample FeatureStore::get(size_t i) const {
  const std::string& token = m_set.token(i);
  std::string path;
  if (!m_cacheDir.empty()) {
    path = (fs::path(m_cacheDir) / fileNameOf(token)).string();
    std::error_code ec;
    if (fs::exists(path, ec)) {
      try {
        CachedSample s = deserialize(readFile(path), path);
        if (s.token != token) throw InputError(path, "feature-cache file holds scene '" + s.token + "'");
        ++m_hits;
        return s;
      } catch (const InputError& e) {
        TD_WARN("rebuilding cache entry: " << e.what());
      }
    }
  }
  CachedSample s = fromFeatures(m_set.load(i));
  ++m_decodes;
  if (!path.empty()) writeFileAtomic(path, serialize(s));
  return s;
}

std::vector<size_t> epochOrder(size_t n, uint64_t seed, int64_t epoch, bool shuffle) {
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = i;
  if (!shuffle || n < 2) return order;
  Rng rng(mix(seed, 0x5eed0000ULL + static_cast<uint64_t>(epoch)));
  for (size_t i = n - 1; i > 0; --i) std::swap(order[i], order[static_cast<size_t>(rng.uniformInt(0, int64_t(i)))]);
  return order;
}

uint64_t sampleSeed(uint64_t seed, int64_t epoch, size_t position) {
  return mix(mix(seed, 0xa11c0000ULL + static_cast<uint64_t>(epoch)), position);
}

TrainBatch collate(const std::vector<CachedSample>& samples, const model::ModelConfig& cfg) {
  const int64_t B = static_cast<int64_t>(samples.size());
  const int H = cfg.camHeight, W = cfg.camWidth, L = cfg.lidarSize, T = cfg.numPoses, N = cfg.bevSize;
  if (T != data::kTargetPoses)
    throw Error("config has num_poses " + std::to_string(T) + " but the data gives " +
                std::to_string(data::kTargetPoses) + " target poses");
  auto cam = torch::empty({B, 3, H, W}, torch::kFloat32);
  auto lidar = torch::empty({B, 1, L, L}, torch::kFloat32);
  auto status = torch::empty({B, 8}, torch::kFloat32);
  auto traj = torch::empty({B, T, 3}, torch::kFloat32);
  auto heat = torch::empty({B, 1, N, N}, torch::kFloat32);
  const BevGrid grid{N, cfg.lidarRange};
  for (int64_t b = 0; b < B; ++b) {
    const CachedSample& s = samples[size_t(b)];
    if (s.camHeight != H || s.camWidth != W)
      throw Error("scene " + s.token + ": camera is " + std::to_string(s.camWidth) + "x" + std::to_string(s.camHeight) +
                  " but the model config expects " + std::to_string(W) + "x" + std::to_string(H) +
                  " (dataset preset and --config differ)");
    if (s.lidarBins != L)
      throw Error("scene " + s.token + ": LiDAR histogram is " + std::to_string(s.lidarBins) +
                  " bins but the model config expects " + std::to_string(L));
    // HWC uint8 -> CHW float / 255, element by element as the planner's `.to(float).div(255.0)` rounds
    // (IEEE division), in plain loops: loader threads must not start LibTorch's OpenMP pools.
    float* cp = cam[b].data_ptr<float>();
    const size_t plane = size_t(H) * W;
    for (size_t px = 0; px < plane; ++px)
      for (size_t c = 0; c < 3; ++c) cp[c * plane + px] = static_cast<float>(s.camera[px * 3 + c]) / 255.0f;
    std::memcpy(lidar[b].data_ptr<float>(), s.lidar.data(), s.lidar.size() * sizeof(float));
    std::memcpy(status[b].data_ptr<float>(), s.ego.status.data(), 8 * sizeof(float));
    std::vector<float> poses, speeds;
    float* tp = traj[b].data_ptr<float>();
    for (int i = 0; i < T; ++i) {
      const Pose2& p = s.ego.target[size_t(i)];
      poses.insert(poses.end(), {float(p.x), float(p.y), float(p.heading)});
      speeds.push_back(float(s.ego.targetSpeeds[size_t(i)]));
      tp[i * 3 + 0] = float(p.x), tp[i * 3 + 1] = float(p.y), tp[i * 3 + 2] = float(p.heading);
    }
    auto hm = gaussianHeatmap(poses, speeds, grid, cfg.target);
    std::memcpy(heat[b].data_ptr<float>(), hm.data(), hm.size() * sizeof(float));
  }
  TrainBatch out;
  out.inputs.camera = cam;
  out.inputs.lidar = lidar;
  out.inputs.status = status;
  out.trajectory = traj;
  out.heatmap = heat;
  for (const CachedSample& s : samples) out.tokens.push_back(s.token);
  return out;
}

DataLoader::DataLoader(const FeatureStore& store, const model::ModelConfig& cfg, LoaderOptions opt)
    : m_store(store), m_cfg(cfg), m_opt(std::move(opt)) {
  if (m_opt.batchSize < 1) throw UsageError("batch size must be >= 1");
  if (m_opt.workers < 0) throw UsageError("workers must be >= 0");
  if (m_opt.prefetch < 1) m_opt.prefetch = 1;
  if (m_opt.world < 1 || m_opt.rank < 0 || m_opt.rank >= m_opt.world) throw UsageError("bad shard rank/world");
  m_opt.augmentation.validate();
}

DataLoader::~DataLoader() { stopWorkers(); }

int64_t DataLoader::batchesPerEpoch() const {
  const int64_t n = static_cast<int64_t>(m_store.size()), b = m_opt.batchSize;
  const int64_t global = m_opt.dropLast ? n / b : (n + b - 1) / b;
  return global / m_opt.world;  // equal count on every rank
}

TrainBatch DataLoader::build(int64_t batch) const {
  const int64_t global = batch * m_opt.world + m_opt.rank;
  const size_t first = static_cast<size_t>(global) * size_t(m_opt.batchSize);
  const size_t last = std::min(first + size_t(m_opt.batchSize), m_order.size());
  std::vector<CachedSample> samples;
  for (size_t pos = first; pos < last; ++pos) {
    CachedSample s = m_store.get(m_order[pos]);
    if (m_opt.augment) {
      Rng rng(sampleSeed(m_opt.seed, m_epoch, pos));
      s.ego = augment(s.ego, m_opt.augmentation, rng);
    }
    samples.push_back(std::move(s));
  }
  return collate(samples, m_cfg);
}

void DataLoader::stopWorkers() {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_stop = true;
  }
  m_cv.notify_all();
  for (auto& t : m_threads) t.join();
  m_threads.clear();
  m_ready.clear();
  m_stop = false;
  m_error = nullptr;
}

void DataLoader::start(int64_t epoch, int64_t firstBatch) {
  stopWorkers();
  m_epoch = epoch;
  m_order = epochOrder(m_store.size(), m_opt.seed, epoch, m_opt.shuffle);
  m_end = batchesPerEpoch();
  m_nextToClaim = m_nextToConsume = std::min(std::max<int64_t>(firstBatch, 0), m_end);
  for (int w = 0; w < m_opt.workers; ++w) m_threads.emplace_back([this] { workerLoop(); });
}

void DataLoader::workerLoop() {
  std::unique_lock<std::mutex> lock(m_mutex);
  for (;;) {
    // Bounded queue: claim a batch only while fewer than `prefetch` are ahead of the consumer.
    m_cv.wait(lock, [&] { return m_stop || m_error || m_nextToClaim >= m_end ||
                                 m_nextToClaim < m_nextToConsume + m_opt.prefetch; });
    if (m_stop || m_error || m_nextToClaim >= m_end) return;
    const int64_t b = m_nextToClaim++;
    lock.unlock();
    TrainBatch batch;
    std::exception_ptr err;
    try {
      batch = build(b);
    } catch (...) {
      err = std::current_exception();
    }
    lock.lock();
    if (err) {
      if (!m_error) m_error = err;
    } else {
      m_ready.emplace(b, std::move(batch));
    }
    m_cv.notify_all();
  }
}

bool DataLoader::next(TrainBatch& out) {
  if (m_nextToConsume >= m_end) return false;
  if (m_threads.empty()) {
    out = build(m_nextToConsume++);
    return true;
  }
  std::unique_lock<std::mutex> lock(m_mutex);
  m_cv.wait(lock, [&] { return m_error || m_ready.count(m_nextToConsume) > 0; });
  if (m_error) std::rethrow_exception(m_error);
  auto it = m_ready.find(m_nextToConsume);
  out = std::move(it->second);
  m_ready.erase(it);
  ++m_nextToConsume;
  lock.unlock();
  m_cv.notify_all();
  return true;
}

}  // namespace td::engine::train
