// engine/train/distributed: a one-rank group's broadcast, which Gloo performs by writing into the
// tensors' memory, still moves their version counters (caches of weight contents rely on them).
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <unistd.h>

#include "engine/train/distributed.hpp"

using namespace td::engine::train;

TEST(Distributed, BroadcastBumpsTheVersionOfWhatItWrites) {
  if (!distributedAvailable()) GTEST_SKIP() << "LibTorch without Gloo";
  DistributedOptions opt;
  opt.world = 1;
  opt.masterPort = 20000 + int(getpid() % 20000);  // apart from the DDP tests' ports
  opt.timeout = std::chrono::seconds(30);
  Distributed dist(opt);
  auto w = torch::randn({4, 3}), b = torch::randn({6}).narrow(0, 1, 3);  // contiguous and a view
  auto strided = torch::randn({3, 4}).t();                                // not contiguous
  const auto w0 = w.clone();
  const int64_t vw = w._version(), vb = b._version(), vs = strided._version();
  dist.broadcast({w, b, strided});
  EXPECT_TRUE(torch::equal(w, w0));  // one rank: the values stay
  EXPECT_GT(w._version(), vw);
  EXPECT_GT(b._version(), vb);
  EXPECT_GT(strided._version(), vs);
}
