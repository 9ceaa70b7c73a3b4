// Data-parallel training end to end: `trajdiff train --nproc 2` and a torchrun-style launch (RANK,
// WORLD_SIZE, MASTER_ADDR, MASTER_PORT) reach the parameters of one process with the same global batch.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "engine/model/trajdiff.hpp"
#include "engine/runtime/checkpoint.hpp"

namespace fs = std::filesystem;
using namespace td::engine;

namespace {

const std::string kBin = TD_TRAJDIFF_BIN;

std::string workDir() { return std::string(TD_BINARY_DIR) + "/tests_tmp/app_train_ddp"; }

int run(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string slurp(const std::string& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

class TrainDdp : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::remove_all(workDir());
    fs::create_directories(workDir());
    // 3 logs of 9 s at the tiny preset: 12 training scenes (the tiny preset has no dropout, so one
    // process and two ranks draw nothing differently).
    ASSERT_EQ(run(kBin + " gen --config tiny --logs 3 --seed 3 --duration 9 --split-ratios 0.67,0.33,0 --out " +
                  data() + " --quiet > /dev/null"),
              0);
  }
  static std::string data() { return workDir() + "/ds"; }
  // lr 1e-4, not the paper's 6e-4: Adam divides each gradient by its own magnitude, so coordinates whose
  // true gradient is zero (attention key biases: softmax ignores a constant shift) take ±lr steps driven
  // by rounding noise alone. Then even one process with 1 vs 2 intra-op threads differs by 1e-5 at lr
  // 6e-4 after 5 steps (3.8e-6 at 1e-4; docs/results.md), so the 1e-5 bound tests the all-reduce and
  // SyncBatchNorm, not Adam's amplification of the last bit.
  static std::string common(const std::string& out) {
    return kBin + " train --config tiny --data " + data() + " --out " + workDir() + "/" + out +
           " --batch 4 --lr 1e-4 --warmup 2 --max-steps 5 --log-every 1 --workers 1 --val-split none --quiet";
  }
};

// Max |a - b| over every parameter and buffer (BatchNorm running statistics included).
double maxAbsDiff(const std::string& a, const std::string& b, int64_t* step = nullptr, std::string* worst = nullptr) {
  const auto ia = runtime::readCheckpointInfo(a), ib = runtime::readCheckpointInfo(b);
  model::TrajDiff ma(ia.config), mb(ib.config);
  runtime::loadCheckpointWeights(a, *ma);
  runtime::loadCheckpointWeights(b, *mb);
  if (step) *step = ib.meta.step;
  double d = 0;
  auto pa = ma->named_parameters(), pb = mb->named_parameters();
  EXPECT_EQ(pa.size(), pb.size());
  auto note = [&](const std::string& name, const torch::Tensor& x, const torch::Tensor& y) {
    const double e = (x.to(torch::kDouble) - y.to(torch::kDouble)).abs().max().item<double>();
    if (e > d && worst) {
      const double scale = y.to(torch::kDouble).abs().max().item<double>();
      *worst = name + " (max |value| " + std::to_string(scale) + ")";
    }
    d = std::max(d, e);
  };
  for (const auto& kv : pa) note(kv.key(), kv.value(), pb[kv.key()]);
  auto ba = ma->named_buffers(), bb = mb->named_buffers();
  for (const auto& kv : ba) note(kv.key(), kv.value(), bb[kv.key()]);
  return d;
}

TEST_F(TrainDdp, TwoRanksMatchOneProcessAfterFiveSteps) {
  ASSERT_EQ(run(common("one") + " --threads 1 > /dev/null"), 0);
  ASSERT_EQ(run(common("two") + " --nproc 2 > /dev/null"), 0);
  int64_t step = 0;
  std::string worst;
  const double d = maxAbsDiff(workDir() + "/one/last.ckpt", workDir() + "/two/last.ckpt", &step, &worst);
  EXPECT_EQ(step, 5);
  EXPECT_LE(d, 1e-5) << "2 ranks (global batch 4 = 2 x 2) vs 1 process (batch 4); largest difference in " << worst;
  // The parameters did move (the comparison is not between two initialisations).
  const auto info = runtime::readCheckpointInfo(workDir() + "/one/last.ckpt");
  model::TrajDiff init(info.config);  // same seed 0 as the runs
  torch::manual_seed(0);
  model::TrajDiff fresh(info.config);
  runtime::loadCheckpointWeights(workDir() + "/one/last.ckpt", *init);
  double moved = 0;
  auto pf = fresh->named_parameters();
  for (const auto& kv : init->named_parameters())
    moved = std::max(moved, (kv.value() - pf[kv.key()]).abs().max().item<double>());
  EXPECT_GT(moved, 1e-4);  // 5 Adam steps of lr <= 1e-4: up to 4.5e-4
  // One log, written by rank 0: 5 step lines, samples counted over both ranks.
  const std::string log = slurp(workDir() + "/two/train.jsonl");
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 5);
  EXPECT_NE(log.find("\"step\":5"), std::string::npos);
  EXPECT_NE(slurp(workDir() + "/two/config.json").find("\"world\": 2"), std::string::npos);
}

TEST_F(TrainDdp, TorchrunStyleEnvironmentLaunch) {
  const std::string port = std::to_string(20000 + (::getpid() % 20000));
  const std::string env = "WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + port;
  const std::string cmd = "(" + env + " RANK=0 " + common("env") + " --threads 1 > /dev/null & p0=$!; " + env + " RANK=1 " +
                          common("env") + " --threads 1 > /dev/null & p1=$!; wait $p0 && wait $p1)";
  ASSERT_EQ(run("bash -c '" + cmd + "'"), 0);
  ASSERT_TRUE(fs::exists(workDir() + "/env/last.ckpt"));
  if (fs::exists(workDir() + "/two/last.ckpt")) {  // same ranks, same threads: the same bits as --nproc 2
    EXPECT_EQ(maxAbsDiff(workDir() + "/env/last.ckpt", workDir() + "/two/last.ckpt"), 0.0);
  }
}

TEST_F(TrainDdp, ClearErrors) {
  // The global batch must split evenly over the ranks.
  EXPECT_EQ(run(kBin + " train --config tiny --data " + data() + " --out " + workDir() +
                "/odd --batch 3 --max-steps 1 --nproc 2 --quiet --val-split none > /dev/null 2>&1"),
            2);
  EXPECT_EQ(run("RANK=5 WORLD_SIZE=2 " + common("bad") + " > /dev/null 2>&1"), 2);  // rank outside the world
  // Resume needs the world the run was trained on.
  ASSERT_EQ(run(common("w1") + " --threads 1 > /dev/null"), 0);
  EXPECT_EQ(run(common("w1") + " --max-steps 6 --resume --nproc 2 > /dev/null 2>&1"), 2);
}

}  // namespace
