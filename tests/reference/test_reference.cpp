// Loads a Python-saved state_dict of the PyTorch mirror (trajdiff_ref.py) and checks that our
// forward, one denoising step and full DDIM plans match the Python numbers (issue 2: max |diff| <=
// 1e-4).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/diffusion/sampler.hpp"
#include "engine/diffusion/scheduler.hpp"
#include "engine/model/trajdiff.hpp"
#include "engine/runtime/checkpoint.hpp"
#include "engine/runtime/pickle_fix.hpp"

namespace fs = std::filesystem;
using namespace td::engine;

namespace {

constexpr double kTol = 1e-4;  // issue 2: heatmap logits and one denoising step
// Full plans, relative to the largest value: both sides run the same float32 arithmetic, so this
// leaves room for summation-order noise but still catches GELU(erf) for GELU(tanh) (~8e-5 relative
// here).
constexpr double kPlanRelTol = 1e-5;

std::string torchPython() {
  if (const char* env = std::getenv("TD_TORCH_PYTHON"); env && *env) return env;
  return TD_TORCH_PYTHON;
}

double maxAbsDiff(const torch::Tensor& a, const torch::Tensor& b) {
  EXPECT_EQ(a.sizes(), b.sizes());
  if (a.sizes() != b.sizes()) return INFINITY;
  return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>();
}

// Everything the Python driver wrote, loaded once for all tests.
struct Reference {
  std::string error;  // non-empty: the setup failed, every test fails with this message
  fs::path dir;
  nlohmann::json meta;
  model::ModelConfig cfg;
  model::TrajDiff net{nullptr};
  std::map<std::string, torch::Tensor> t;  // reference.pt
  std::map<std::string, torch::Tensor> stateDict;

  const torch::Tensor& at(const std::string& k) const {
    auto it = t.find(k);
    if (it == t.end()) throw Error("reference.pt has no tensor '" + k + "'");
    return it->second;
  }
};

std::map<std::string, torch::Tensor> readTensorDict(const fs::path& p) {
  const std::string bytes = readFile(p.string());
  auto iv = runtime::loadTorchSavedDict(std::vector<char>(bytes.begin(), bytes.end()));
  if (!iv.isGenericDict()) throw InputError(p.string(), "expected a dict of tensors");
  std::map<std::string, torch::Tensor> out;
  for (const auto& kv : iv.toGenericDict()) out[kv.key().toStringRef()] = kv.value().toTensor();
  return out;
}

Reference& reference() {
  static Reference r = [] {
    Reference r;
    try {
      const std::string py = torchPython();
      if (py.empty())
        throw Error(
            "no Python interpreter with torch + numpy was found at configure time "
            "(install python3-torch python3-numpy via scripts/install-deps.sh and re-run cmake, or "
            "set "
            "TD_TORCH_PYTHON=/path/to/python3)");
      std::string tmpl = (fs::temp_directory_path() / "td_reference_XXXXXX").string();
      if (!mkdtemp(tmpl.data()))
        throw Error("cannot create a temp dir under " + fs::temp_directory_path().string());
      r.dir = tmpl;
      const fs::path script = fs::path(TD_SOURCE_DIR) / "tests/reference/make_reference.py";
      const fs::path log = r.dir / "make_reference.log";
      const std::string cmd = "'" + py + "' '" + script.string() + "' --config tiny --out '" +
                              r.dir.string() + "' > '" + log.string() + "' 2>&1";
      const int rc = std::system(cmd.c_str());
      if (rc != 0) {
        std::string out = fs::exists(log) ? readFile(log.string()) : std::string("(no log)");
        throw Error("the PyTorch reference driver failed (exit " + std::to_string(rc) +
                    "): " + cmd + "\n" + out);
      }
      r.meta = nlohmann::json::parse(readFile((r.dir / "meta.json").string()));
      r.cfg = model::loadModelConfig(r.meta.at("config").get<std::string>());
      torch::manual_seed(99);  // our own init must not matter: every tensor is overwritten
      r.net = model::TrajDiff(r.cfg);
      runtime::loadPythonStateDict((r.dir / "state_dict.pt").string(), *r.net);
      r.net->eval();
      r.t = readTensorDict(r.dir / "reference.pt");
      r.stateDict = readTensorDict(r.dir / "state_dict.pt");
    } catch (const std::exception& e) {
      r.error = e.what();
    }
    return r;
  }();
  return r;
}

class PyTorchReference : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(reference().error.empty()) << reference().error; }
  static void TearDownTestSuite() {
    if (!reference().dir.empty() && !std::getenv("TD_KEEP_REFERENCE")) {
      std::error_code ec;
      fs::remove_all(reference().dir, ec);
    }
  }
};

model::SceneEncoding encodeReference(Reference& r) {
  model::SceneBatch b{r.at("camera"), r.at("lidar"), r.at("status"), torch::Tensor()};
  return r.net->encode(b);
}

}  // namespace

TEST_F(PyTorchReference, StateDictLoadsEveryTensorByName) {
  auto& r = reference();
  // loadPythonStateDict is strict both ways, so equal counts and equal values prove a full mapping.
  const auto params = r.net->named_parameters(true);
  const auto buffers = r.net->named_buffers(true);
  EXPECT_EQ(params.size() + buffers.size(), r.stateDict.size());
  for (const auto& kv : r.stateDict) {
    const torch::Tensor* mine = params.find(kv.first);
    if (!mine) mine = buffers.find(kv.first);
    ASSERT_NE(mine, nullptr) << kv.first;
    EXPECT_TRUE(torch::equal(mine->to(kv.second.scalar_type()), kv.second)) << kv.first;
  }
  // The driver sets num_batches_tracked to 7 and re-draws the adaLN weights (ours start at zero).
  EXPECT_EQ(buffers["backbone.image_encoder.layer1.0.bn1.num_batches_tracked"].item<int64_t>(), 7);
  EXPECT_GT(params["dit.blocks.0.adaLN_modulation.weight"].abs().max().item<float>(), 0.1f);
}

TEST_F(PyTorchReference, HeatmapLogitsMatch) {
  auto& r = reference();
  c10::InferenceMode guard;
  auto e = encodeReference(r);
  const double dLogits = maxAbsDiff(e.heatmap_logits, r.at("heatmap_logits"));
  // Intermediates localise a mismatch when the logits differ.
  const double dBev = maxAbsDiff(e.bev, r.at("bev"));
  const double dEgo = maxAbsDiff(e.ego, r.at("ego"));
  const double dTraj = maxAbsDiff(e.traj_bev, r.at("traj_bev"));
  const double dEgoQ = maxAbsDiff(e.cond.ego, r.at("ego_q"));
  const double dQbev = maxAbsDiff(e.cond.qbev, r.at("qbev"));
  std::cout << "max|diff| F_bev " << dBev << "  F_ego " << dEgo << "  heatmap_logits " << dLogits
            << "  F_traj " << dTraj << "  ego_q " << dEgoQ << "  Q_BEV " << dQbev
            << "  (|logits| max " << r.at("heatmap_logits").abs().max().item<float>() << ")\n";
  EXPECT_LE(dBev, kTol);
  EXPECT_LE(dEgo, kTol);
  EXPECT_LE(dLogits, kTol);
  EXPECT_LE(dTraj, kTol);
  EXPECT_LE(dEgoQ, kTol);
  EXPECT_LE(dQbev, kTol);
  // Not a vacuous comparison: the logits vary over the map and between the two scenes.
  EXPECT_GT(r.at("heatmap_logits").std().item<float>(), 1e-2f);
  EXPECT_GT((r.at("heatmap_logits")[0] - r.at("heatmap_logits")[1]).abs().max().item<float>(),
            1e-2f);
}

TEST_F(PyTorchReference, OneDenoisingStepMatches) {
  auto& r = reference();
  c10::InferenceMode guard;
  auto e = encodeReference(r);
  auto eps = r.net->denoise(r.at("step_xt"), r.at("step_t"), e.cond);
  const double d = maxAbsDiff(eps, r.at("step_eps"));
  std::cout << "one DiT step, t = " << r.at("step_t")[0].item<int64_t>() << "/"
            << r.at("step_t")[1].item<int64_t>() << ": max|diff| eps " << d << " (|eps| max "
            << r.at("step_eps").abs().max().item<float>() << ")\n";
  EXPECT_LE(d, kTol);
  EXPECT_GT(r.at("step_eps").abs().max().item<float>(), 0.1f);  // adaLN-Zero init would give 0
}

TEST_F(PyTorchReference, DdimPlansMatch) {
  auto& r = reference();
  c10::InferenceMode guard;
  auto e = encodeReference(r);
  model::DitCondition scene0;
  scene0.ego = e.cond.ego.narrow(0, 0, 1);
  scene0.qbev = e.cond.qbev.narrow(0, 0, 1);
  diffusion::NoiseScheduler sched(r.cfg.diffusion);
  diffusion::TrajectoryNormalizer norm(r.cfg.norm);
  for (const auto& p : r.meta.at("plans")) {
    const std::string name = p.at("name");
    SCOPED_TRACE(name);
    diffusion::SampleOptions opt;
    opt.k = p.at("k");
    opt.seed = p.at("seed");
    opt.eta = p.at("eta");
    opt.steps = p.at("steps");
    opt.numPoses = r.cfg.numPoses;
    opt.clipSample = r.cfg.diffusion.clipSample;
    auto cond = scene0.repeat(opt.k);
    auto res = diffusion::sample(
        sched, norm,
        [&](const torch::Tensor& xt, const torch::Tensor& t, int) {
          return r.net->denoise(xt, t, cond);
        },
        opt);
    EXPECT_EQ(res.trace.timesteps, p.at("timesteps").get<std::vector<int>>());
    const int K = opt.k, T = r.cfg.numPoses, S = opt.steps;
    auto xt = torch::from_blob(const_cast<float*>(res.trace.xt.data()), {S + 1, K, T, 3}).clone();
    auto x0 = torch::from_blob(const_cast<float*>(res.trace.x0.data()), {S, K, T, 3}).clone();
    // Same seed, same generator: the starting noise must be the very same numbers.
    const double dNoise = maxAbsDiff(norm.normalize(xt[0]), r.at(name + "_xT"));
    EXPECT_LE(dNoise, 1e-5);
    // Random weights predict O(1) noise that is not the true noise, so x0 grows to ~1e2
    // (normalised); compare relative to the magnitude (float32 noise), per step and at the end.
    const auto& refX0 = r.at(name + "_x0");
    const auto& refTraj = r.at(name + "_traj");
    const double scaleX0 = std::max(1.0, refX0.abs().max().item<double>());
    const double scaleTr = std::max(1.0, refTraj.abs().max().item<double>());
    const double dX0 = maxAbsDiff(norm.normalize(x0), refX0);
    const double dTr = maxAbsDiff(res.trajectories, refTraj);
    std::cout << name << " (K=" << K << ", eta=" << opt.eta << ", " << S << " steps): x_T "
              << dNoise << ", x0 max|diff| " << dX0 << " of " << scaleX0
              << ", trajectories max|diff| " << dTr << " m of " << scaleTr << " m\n";
    EXPECT_LE(dX0, kPlanRelTol * scaleX0);
    EXPECT_LE(dTr, kPlanRelTol * scaleTr);
  }
}

TEST_F(PyTorchReference, MismatchedConfigIsRejectedWithTheTensorName) {
  auto& r = reference();
  auto cfg = r.cfg;
  cfg.dModel = 64;  // every d_model-sized tensor now has the wrong shape
  model::TrajDiff other(cfg);
  const std::string path = (r.dir / "state_dict.pt").string();
  try {
    runtime::loadPythonStateDict(path, *other);
    FAIL() << "a state_dict for d_model " << r.cfg.dModel << " loaded into a d_model 64 model";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("shape"), std::string::npos) << msg;
  }
}
