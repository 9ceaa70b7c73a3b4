// ModelConfig <-> JSON (missing keys keep their defaults, unknown keys are errors) and preset lookup.
#include "engine/model/config.hpp"

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"

namespace td::engine::model {
using nlohmann::json;

namespace {
template <typename T>
void get(const json& j, const char* key, T& out, std::set<std::string>& seen) {
  seen.insert(key);
  if (j.contains(key)) out = j.at(key).get<T>();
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
           {"use_bev_cross_attn", c.useBevCrossAttn},
           {"diffusion", {{"train_steps", d.trainSteps}, {"schedule", d.schedule},
                          {"beta_start", d.betaStart}, {"beta_end", d.betaEnd},
                          {"sample_steps", d.sampleSteps}, {"eta", d.eta},
                          {"clip_sample", d.clipSample}}},
           {"norm", {{"x", {n.xLo, n.xHi}}, {"y", {n.yLo, n.yHi}}, {"heading", {n.hLo, n.hHi}}}},
           {"target", {{"gamma", t.gamma}, {"sigma_min", t.sigmaMin},
                       {"constant_sigma", t.constantSigma}, {"focal_alpha", t.focalAlpha},
                       {"focal_gamma", t.focalGamma}, {"w_bev", t.wBev}, {"w_diff", t.wDiff}}}};
}

void from_json(const json& j, ModelConfig& c) {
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
  s.insert("backbone");
  if (j.contains("backbone")) {
    const json& b = j.at("backbone");
    std::set<std::string> sb;
    auto& o = c.backbone;
    get(b, "channels", o.channels, sb);
    get(b, "blocks", o.blocks, sb);
    get(b, "stem", o.stem, sb);
    get(b, "gpt_layers", o.gptLayers, sb);
    get(b, "gpt_heads", o.gptHeads, sb);
    get(b, "dropout", o.dropout, sb);
    get(b, "fpn_channels", o.fpnChannels, sb);
    std::vector<int> a;
    sb.insert("img_anchor");
    if (b.contains("img_anchor")) {
      a = b.at("img_anchor").get<std::vector<int>>();
      if (a.size() != 2) throw Error("config: backbone.img_anchor must be [H, W]");
      o.imgAnchorH = a[0], o.imgAnchorW = a[1];
    }
    sb.insert("lidar_anchor");
    if (b.contains("lidar_anchor")) {
      a = b.at("lidar_anchor").get<std::vector<int>>();
      if (a.size() != 2) throw Error("config: backbone.lidar_anchor must be [H, W]");
      o.lidarAnchorH = a[0], o.lidarAnchorW = a[1];
    }
    checkUnknown(b, sb, "backbone.");
  }
  s.insert("diffusion");
  if (j.contains("diffusion")) {
    const json& d = j.at("diffusion");
    std::set<std::string> sd;
    auto& o = c.diffusion;
    get(d, "train_steps", o.trainSteps, sd);
    get(d, "schedule", o.schedule, sd);
    get(d, "beta_start", o.betaStart, sd);
    get(d, "beta_end", o.betaEnd, sd);
    get(d, "sample_steps", o.sampleSteps, sd);
    get(d, "eta", o.eta, sd);
    get(d, "clip_sample", o.clipSample, sd);
    checkUnknown(d, sd, "diffusion.");
  }
  s.insert("norm");
  if (j.contains("norm")) {
    const json& n = j.at("norm");
    std::set<std::string> sn{"x", "y", "heading"};
    auto pair = [&](const char* k, double& lo, double& hi) {
      if (!n.contains(k)) return;
      auto v = n.at(k).get<std::vector<double>>();
      if (v.size() != 2 || !(v[1] > v[0]))
        throw Error(std::string("config: norm.") + k + " must be [lo, hi] with hi > lo");
      lo = v[0], hi = v[1];
    };
    pair("x", c.norm.xLo, c.norm.xHi);
    pair("y", c.norm.yLo, c.norm.yHi);
    pair("heading", c.norm.hLo, c.norm.hHi);
    checkUnknown(n, sn, "norm.");
  }
  s.insert("target");
  if (j.contains("target")) {
    const json& t = j.at("target");
    std::set<std::string> st;
    auto& o = c.target;
    get(t, "gamma", o.gamma, st);
    get(t, "sigma_min", o.sigmaMin, st);
    get(t, "constant_sigma", o.constantSigma, st);
    get(t, "focal_alpha", o.focalAlpha, st);
    get(t, "focal_gamma", o.focalGamma, st);
    get(t, "w_bev", o.wBev, st);
    get(t, "w_diff", o.wDiff, st);
    checkUnknown(t, st, "target.");
  }
  checkUnknown(j, s, "");
}

void ModelConfig::validate() const {
  auto need = [](bool ok, const std::string& what) {
    if (!ok) throw Error("config: " + what);
  };
  need(variant == "trajdiff" || variant == "ego_mlp", "variant must be trajdiff or ego_mlp");
  need(camWidth > 0 && camHeight > 0 && camWidth % 32 == 0 && camHeight % 32 == 0,
       "cam_width/cam_height must be positive multiples of 32");
  need(lidarSize > 0 && lidarSize % 32 == 0, "lidar_size must be a positive multiple of 32");
  need(bevSize > 0 && bevSize % heatmapDownsample == 0,
       "bev_size must be a multiple of heatmap_downsample");
  need(dModel % heads == 0, "d_model must be divisible by heads");
  need(backbone.channels.size() == 4 && backbone.blocks.size() == 4,
       "backbone.channels and backbone.blocks need 4 stages");
  for (int ch : backbone.channels)
    need(ch % backbone.gptHeads == 0, "backbone.channels must be divisible by gpt_heads");
  need(numPoses > 0, "num_poses must be positive");
  need(statusDim == 8, "status_dim must be 8 (command one-hot(4), vx, vy, ax, ay)");
  need(diffusion.trainSteps > 1, "diffusion.train_steps must be > 1");
  need(diffusion.sampleSteps >= 1 && diffusion.sampleSteps <= diffusion.trainSteps,
       "diffusion.sample_steps must be in [1, train_steps]");
  need(diffusion.schedule == "linear" || diffusion.schedule == "scaled_linear" ||
           diffusion.schedule == "cosine",
       "diffusion.schedule must be linear, scaled_linear or cosine");
  need(target.sigmaMin > 0, "target.sigma_min must be > 0");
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
