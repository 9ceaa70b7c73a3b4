// ModelConfig <-> JSON (missing keys keep their defaults, unknown keys are errors) and preset lookup.
#include "engine/model/config.hpp"

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>
#include <type_traits>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"

namespace td::engine::model {
using nlohmann::json;

namespace {
// A value for an error message: scalars as written, containers by type only (a deeply nested value would
// make dump() recurse without bound).
std::string brief(const json& v) {
  if (v.is_structured()) return std::string("a JSON ") + v.type_name();
  std::string s = v.dump();
  return s.size() > 80 ? s.substr(0, 77) + "..." : s;
}

// JSON numbers are range-checked before conversion (a 1e99 or 3e9 into an int would be undefined
// behaviour or wrap); every error names the field.
int toInt(const json& v, const std::string& field) {
  if (v.is_number_integer()) {
    const bool tooBig = v.is_number_unsigned() ? v.get<uint64_t>() > uint64_t(std::numeric_limits<int>::max())
                                               : (v.get<int64_t>() > std::numeric_limits<int>::max() ||
                                                  v.get<int64_t>() < std::numeric_limits<int>::min());
    if (tooBig) throw Error("config: field '" + field + "' = " + brief(v) + " is out of range");
    return v.get<int>();
  }
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (!(d == std::floor(d)) || !(std::abs(d) <= double(std::numeric_limits<int>::max())))
      throw Error("config: field '" + field + "' = " + brief(v) + " must be an integer in range");
    return int(d);
  }
  throw Error("config: field '" + field + "' must be an integer, got " + brief(v));
}
double toDouble(const json& v, const std::string& field) {
  if (!v.is_number()) throw Error("config: field '" + field + "' must be a number, got " + brief(v));
  return v.get<double>();
}
std::vector<int> toInts(const json& v, const std::string& field) {
  if (!v.is_array()) throw Error("config: field '" + field + "' must be an array of integers, got " + brief(v));
  std::vector<int> out;
  for (size_t i = 0; i < v.size(); ++i) out.push_back(toInt(v[i], field + "[" + std::to_string(i) + "]"));
  return out;
}

// Reads `where + key` into `out` when present.
template <typename T>
void get(const json& j, const char* key, T& out, std::set<std::string>& seen, const std::string& where = "") {
  seen.insert(key);
  if (!j.contains(key)) return;
  const json& v = j.at(key);
  const std::string field = where + key;
  if constexpr (std::is_same_v<T, int>) {
    out = toInt(v, field);
  } else if constexpr (std::is_same_v<T, double>) {
    out = toDouble(v, field);
  } else if constexpr (std::is_same_v<T, bool>) {
    if (!v.is_boolean()) throw Error("config: field '" + field + "' must be true or false, got " + brief(v));
    out = v.get<bool>();
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!v.is_string()) throw Error("config: field '" + field + "' must be a string, got " + brief(v));
    out = v.get<std::string>();
  } else {
    static_assert(std::is_same_v<T, std::vector<int>>);
    out = toInts(v, field);
  }
}
void checkUnknown(const json& j, const std::set<std::string>& seen, const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!seen.count(it.key())) throw Error("config: unknown key '" + where + it.key() + "'");
}
}  // namespace

void to_json(json& j, const ModelConfig& c) {
  const auto& b = c.backbone;
  const auto& d = c.diffusion;
  const auto& n = c.norm;
  const auto& t = c.target;
  j = json{{"name", c.name}, {"variant", c.variant}, {"cam_width", c.camWidth},
           {"cam_height", c.camHeight}, {"lidar_size", c.lidarSize}, {"lidar_range", c.lidarRange},
           {"bev_size", c.bevSize}, {"d_model", c.dModel}, {"status_dim", c.statusDim},
           {"backbone", {{"channels", b.channels}, {"blocks", b.blocks}, {"stem", b.stem},
                         {"gpt_layers", b.gptLayers}, {"gpt_heads", b.gptHeads},
                         {"img_anchor", {b.imgAnchorH, b.imgAnchorW}},
                         {"lidar_anchor", {b.lidarAnchorH, b.lidarAnchorW}},
                         {"dropout", b.dropout}, {"fpn_channels", b.fpnChannels}}},
           {"heatmap_downsample", c.heatmapDownsample}, {"heatmap_layers", c.heatmapLayers},
           {"heads", c.heads}, {"ffn_mult", c.ffnMult}, {"ego_bev_layers", c.egoBevLayers},
           {"qformer_queries", c.qformerQueries}, {"qformer_layers", c.qformerLayers},
           {"dit_depth", c.ditDepth}, {"num_poses", c.numPoses},
           {"use_trajbev", c.useTrajBev}, {"use_ego_bev", c.useEgoBev},
           {"use_bev_cross_attn", c.useBevCrossAttn}, {"ego_status_condition", c.egoStatusCondition},
           {"diffusion", {{"train_steps", d.trainSteps}, {"schedule", d.schedule},
                          {"beta_start", d.betaStart}, {"beta_end", d.betaEnd},
                          {"sample_steps", d.sampleSteps}, {"eta", d.eta},
                          {"clip_sample", d.clipSample}, {"noise_scale", d.noiseScale},
                          {"train_noise_draws", d.trainNoiseDraws}}},
           {"norm", {{"x", {n.xLo, n.xHi}}, {"y", {n.yLo, n.yHi}}, {"heading", {n.hLo, n.hHi}}}},
           {"target", {{"gamma", t.gamma}, {"sigma_min", t.sigmaMin},
                       {"constant_sigma", t.constantSigma}, {"focal_alpha", t.focalAlpha},
                       {"focal_gamma", t.focalGamma}, {"w_bev", t.wBev}, {"w_diff", t.wDiff},
                       {"focal_reduction", t.focalReduction}}}};
}

void from_json(const json& j, ModelConfig& c) {
  if (!j.is_object()) throw Error("config: must be a JSON object, got " + std::string(j.type_name()));
  std::set<std::string> s;
  get(j, "name", c.name, s);
  get(j, "variant", c.variant, s);
  get(j, "cam_width", c.camWidth, s);
  get(j, "cam_height", c.camHeight, s);
  get(j, "lidar_size", c.lidarSize, s);
  get(j, "lidar_range", c.lidarRange, s);
  get(j, "bev_size", c.bevSize, s);
  get(j, "d_model", c.dModel, s);
  get(j, "status_dim", c.statusDim, s);
  get(j, "heatmap_downsample", c.heatmapDownsample, s);
  get(j, "heatmap_layers", c.heatmapLayers, s);
  get(j, "heads", c.heads, s);
  get(j, "ffn_mult", c.ffnMult, s);
  get(j, "ego_bev_layers", c.egoBevLayers, s);
  get(j, "qformer_queries", c.qformerQueries, s);
  get(j, "qformer_layers", c.qformerLayers, s);
  get(j, "dit_depth", c.ditDepth, s);
  get(j, "num_poses", c.numPoses, s);
  get(j, "use_trajbev", c.useTrajBev, s);
  get(j, "use_ego_bev", c.useEgoBev, s);
  get(j, "use_bev_cross_attn", c.useBevCrossAttn, s);
  c.egoStatusCondition = false;  // absent: a config from before the switch (see config.hpp)
  get(j, "ego_status_condition", c.egoStatusCondition, s);
  s.insert("backbone");
  if (j.contains("backbone")) {
    const json& b = j.at("backbone");
    if (!b.is_object()) throw Error("config: field 'backbone' must be an object");
    std::set<std::string> sb;
    auto& o = c.backbone;
    get(b, "channels", o.channels, sb, "backbone.");
    get(b, "blocks", o.blocks, sb, "backbone.");
    get(b, "stem", o.stem, sb, "backbone.");
    get(b, "gpt_layers", o.gptLayers, sb, "backbone.");
    get(b, "gpt_heads", o.gptHeads, sb, "backbone.");
    get(b, "dropout", o.dropout, sb, "backbone.");
    get(b, "fpn_channels", o.fpnChannels, sb, "backbone.");
    std::vector<int> a;
    sb.insert("img_anchor");
    if (b.contains("img_anchor")) {
      a = toInts(b.at("img_anchor"), "backbone.img_anchor");
      if (a.size() != 2) throw Error("config: backbone.img_anchor must be [H, W]");
      o.imgAnchorH = a[0], o.imgAnchorW = a[1];
    }
    sb.insert("lidar_anchor");
    if (b.contains("lidar_anchor")) {
      a = toInts(b.at("lidar_anchor"), "backbone.lidar_anchor");
      if (a.size() != 2) throw Error("config: backbone.lidar_anchor must be [H, W]");
      o.lidarAnchorH = a[0], o.lidarAnchorW = a[1];
    }
    checkUnknown(b, sb, "backbone.");
  }
  s.insert("diffusion");
  if (j.contains("diffusion")) {
    const json& d = j.at("diffusion");
    if (!d.is_object()) throw Error("config: field 'diffusion' must be an object");
    std::set<std::string> sd;
    auto& o = c.diffusion;
    get(d, "train_steps", o.trainSteps, sd, "diffusion.");
    get(d, "schedule", o.schedule, sd, "diffusion.");
    get(d, "beta_start", o.betaStart, sd, "diffusion.");
    get(d, "beta_end", o.betaEnd, sd, "diffusion.");
    get(d, "sample_steps", o.sampleSteps, sd, "diffusion.");
    get(d, "eta", o.eta, sd, "diffusion.");
    get(d, "clip_sample", o.clipSample, sd, "diffusion.");
    get(d, "noise_scale", o.noiseScale, sd, "diffusion.");
    get(d, "train_noise_draws", o.trainNoiseDraws, sd, "diffusion.");
    checkUnknown(d, sd, "diffusion.");
  }
  s.insert("norm");
  if (j.contains("norm")) {
    const json& n = j.at("norm");
    if (!n.is_object()) throw Error("config: field 'norm' must be an object");
    std::set<std::string> sn{"x", "y", "heading"};
    auto pair = [&](const char* k, double& lo, double& hi) {
      if (!n.contains(k)) return;
      const json& a = n.at(k);
      if (!a.is_array() || a.size() != 2)
        throw Error(std::string("config: norm.") + k + " must be [lo, hi] with hi > lo");
      const std::vector<double> v{toDouble(a[0], std::string("norm.") + k + "[0]"),
                                  toDouble(a[1], std::string("norm.") + k + "[1]")};
      if (!(v[1] > v[0]))
        throw Error(std::string("config: norm.") + k + " must be [lo, hi] with hi > lo");
      lo = v[0], hi = v[1];
    };
    pair("x", c.norm.xLo, c.norm.xHi);
    pair("y", c.norm.yLo, c.norm.yHi);
    pair("heading", c.norm.hLo, c.norm.hHi);
    checkUnknown(n, sn, "norm.");
  }
  s.insert("target");
  c.target.focalReduction = "positives";  // absent: a config from before the choice (see config.hpp)
  if (j.contains("target")) {
    const json& t = j.at("target");
    if (!t.is_object()) throw Error("config: field 'target' must be an object");
    std::set<std::string> st;
    auto& o = c.target;
    get(t, "gamma", o.gamma, st, "target.");
    get(t, "sigma_min", o.sigmaMin, st, "target.");
    get(t, "constant_sigma", o.constantSigma, st, "target.");
    get(t, "focal_alpha", o.focalAlpha, st, "target.");
    get(t, "focal_gamma", o.focalGamma, st, "target.");
    get(t, "w_bev", o.wBev, st, "target.");
    get(t, "w_diff", o.wDiff, st, "target.");
    get(t, "focal_reduction", o.focalReduction, st, "target.");
    checkUnknown(t, st, "target.");
  }
  checkUnknown(j, s, "");
}

// Every field is range-checked before any arithmetic on it (a 0 divisor would raise SIGFPE, an absurd size
// would reach LibTorch as a multi-gigabyte allocation). Bounds are generous: the paper preset is far
// inside them.
void ModelConfig::validate() const {
  auto fail = [](const std::string& field, const std::string& what) {
    throw Error("config: field '" + field + "' " + what);
  };
  auto range = [&](const std::string& field, long long v, long long lo, long long hi) {
    if (v < lo || v > hi)
      fail(field, "= " + std::to_string(v) + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  };
  auto real = [&](const std::string& field, double v, double lo, double hi, bool loOpen = false, bool hiOpen = false) {
    const bool ok = std::isfinite(v) && (loOpen ? v > lo : v >= lo) && (hiOpen ? v < hi : v <= hi);
    if (!ok) {
      std::ostringstream o;
      o << "= " << v << " must be a finite number in " << (loOpen ? "(" : "[") << lo << ", " << hi
        << (hiOpen ? ")" : "]");
      fail(field, o.str());
    }
  };
  auto multiple = [&](const std::string& field, long long v, long long of, const std::string& ofName) {
    if (v % of != 0)
      fail(field, "= " + std::to_string(v) + " must be a multiple of " + ofName + " (" + std::to_string(of) + ")");
  };
  if (name.size() > 256) fail("name", "is longer than 256 characters");
  if (variant != "trajdiff" && variant != "ego_mlp") fail("variant", "= '" + variant + "' must be trajdiff or ego_mlp");
  range("cam_width", camWidth, 32, 4096);
  multiple("cam_width", camWidth, 32, "32");
  range("cam_height", camHeight, 32, 4096);
  multiple("cam_height", camHeight, 32, "32");
  range("lidar_size", lidarSize, 32, 2048);
  multiple("lidar_size", lidarSize, 32, "32");
  real("lidar_range", lidarRange, 0.0, 1000.0, true);
  range("heatmap_downsample", heatmapDownsample, 1, 64);
  range("bev_size", bevSize, 1, 512);
  multiple("bev_size", bevSize, heatmapDownsample, "heatmap_downsample");
  range("heads", heads, 1, 256);
  range("d_model", dModel, 1, 4096);
  multiple("d_model", dModel, heads, "heads");
  range("status_dim", statusDim, 8, 8);
  range("heatmap_layers", heatmapLayers, 1, 64);
  range("ffn_mult", ffnMult, 1, 16);
  range("ego_bev_layers", egoBevLayers, 1, 64);
  range("qformer_queries", qformerQueries, 1, 4096);
  range("qformer_layers", qformerLayers, 1, 64);
  range("dit_depth", ditDepth, 1, 64);
  if (numPoses != 8) fail("num_poses", "= " + std::to_string(numPoses) + " must be 8 (the 4 s horizon at 2 Hz of the data)");

  const auto& b = backbone;
  if (b.channels.size() != 4) fail("backbone.channels", "needs 4 stages, got " + std::to_string(b.channels.size()));
  if (b.blocks.size() != 4) fail("backbone.blocks", "needs 4 stages, got " + std::to_string(b.blocks.size()));
  range("backbone.gpt_heads", b.gptHeads, 1, 256);
  for (size_t i = 0; i < 4; ++i) {
    const std::string ci = "backbone.channels[" + std::to_string(i) + "]";
    range(ci, b.channels[i], 1, 4096);
    multiple(ci, b.channels[i], b.gptHeads, "backbone.gpt_heads");
    range("backbone.blocks[" + std::to_string(i) + "]", b.blocks[i], 1, 64);
  }
  range("backbone.stem", b.stem, 1, 4096);
  range("backbone.gpt_layers", b.gptLayers, 0, 64);
  range("backbone.img_anchor[0]", b.imgAnchorH, 1, 256);
  range("backbone.img_anchor[1]", b.imgAnchorW, 1, 256);
  range("backbone.lidar_anchor[0]", b.lidarAnchorH, 1, 256);
  range("backbone.lidar_anchor[1]", b.lidarAnchorW, 1, 256);
  real("backbone.dropout", b.dropout, 0.0, 1.0, false, true);
  range("backbone.fpn_channels", b.fpnChannels, 1, 4096);

  const auto& d = diffusion;
  range("diffusion.train_steps", d.trainSteps, 2, 100000);
  range("diffusion.sample_steps", d.sampleSteps, 1, d.trainSteps);
  if (d.schedule != "linear" && d.schedule != "scaled_linear" && d.schedule != "cosine")
    fail("diffusion.schedule", "= '" + d.schedule + "' must be linear, scaled_linear or cosine");
  // β are variances of the added noise per step (Eq. 3): 0 < β_start < β_end < 1, or ᾱ_t leaves (0, 1).
  real("diffusion.beta_start", d.betaStart, 0.0, 1.0, true, true);
  real("diffusion.beta_end", d.betaEnd, 0.0, 1.0, true, true);
  if (!(d.betaEnd > d.betaStart)) fail("diffusion.beta_end", "must be greater than diffusion.beta_start");
  real("diffusion.eta", d.eta, 0.0, 1.0);
  real("diffusion.clip_sample", d.clipSample, 0.0, 1e6);
  real("diffusion.noise_scale", d.noiseScale, 0.0, 100.0, true);
  range("diffusion.train_noise_draws", d.trainNoiseDraws, 1, 64);

  auto span = [&](const std::string& field, double lo, double hi) {
    if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo)) fail(field, "must be [lo, hi], finite, with hi > lo");
  };
  span("norm.x", norm.xLo, norm.xHi);
  span("norm.y", norm.yLo, norm.yHi);
  span("norm.heading", norm.hLo, norm.hHi);

  const auto& t = target;
  real("target.gamma", t.gamma, 0.0, 100.0);
  real("target.sigma_min", t.sigmaMin, 0.0, 1000.0, true);
  real("target.constant_sigma", t.constantSigma, 0.0, 1000.0);
  real("target.focal_alpha", t.focalAlpha, 0.0, 100.0);
  real("target.focal_gamma", t.focalGamma, 0.0, 100.0);
  real("target.w_bev", t.wBev, 0.0, 1e6);
  real("target.w_diff", t.wDiff, 0.0, 1e6);
  if (t.focalReduction != "sum" && t.focalReduction != "mean" && t.focalReduction != "positives")
    fail("target.focal_reduction", "= '" + t.focalReduction + "' must be sum, mean or positives");
}

std::string assetsDir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("TD_ASSETS_DIR")) return env;
#ifdef TD_SOURCE_DIR
  if (fs::exists(fs::path(TD_SOURCE_DIR) / "assets")) return (fs::path(TD_SOURCE_DIR) / "assets").string();
#endif
  return "assets";
}

ModelConfig loadModelConfig(const std::string& nameOrPath) {
  namespace fs = std::filesystem;
  std::string path = nameOrPath;
  if (!fs::exists(path) && nameOrPath.find('/') == std::string::npos &&
      nameOrPath.find(".json") == std::string::npos)
    path = (fs::path(assetsDir()) / "configs" / (nameOrPath + ".json")).string();
  if (!fs::exists(path))
    throw InputError(path, "no such config (presets: paper, small, tiny, or a JSON file)");
  json j;
  try {
    j = json::parse(readFile(path));
  } catch (const json::exception& e) {
    throw InputError(path, std::string("invalid JSON: ") + e.what());
  }
  ModelConfig c;
  try {
    c = j.get<ModelConfig>();
    c.validate();
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path, e.what());
  }
  return c;
}

}  // namespace td::engine::model
