// Data-parallel training on LibTorch's own distributed engine: c10d ProcessGroupGloo over a TCPStore
// rendezvous, configured torchrun-style (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT) — see docs/training.md.
#pragma once
#include <torch/torch.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

namespace td::engine::train {

struct DistributedOptions {
  int rank = 0, world = 1;
  std::string masterAddr = "127.0.0.1";
  int masterPort = 29500;
  std::chrono::milliseconds timeout{std::chrono::minutes(30)};  // rendezvous and every collective
};

// Reads RANK, WORLD_SIZE, MASTER_ADDR (default 127.0.0.1) and MASTER_PORT (default 29500). Returns
// false when WORLD_SIZE is unset (a single process); throws UsageError on malformed values.
bool distributedOptionsFromEnvironment(DistributedOptions& out);

// True when this LibTorch was built with Gloo and the project was compiled against its headers.
bool distributedAvailable();

class Distributed {
 public:
  // Joins the group (blocks until all `world` ranks have connected, or throws after the timeout).
  explicit Distributed(const DistributedOptions& opt);
  ~Distributed();
  Distributed(const Distributed&) = delete;
  Distributed& operator=(const Distributed&) = delete;

  int rank() const { return m_rank; }
  int world() const { return m_world; }

  // Averages the gradients of `params` over all ranks in one flat all-reduce (a parameter whose grad is
  // undefined counts as zeros, so every rank sends the same layout), and averages `scalars` alongside.
  void averageGradients(const std::vector<torch::Tensor>& params, std::vector<double>& scalars);
  // Sum of one number over all ranks (float64).
  double sum(double v);
  // Sum over ranks; differentiable (backward all-reduces the incoming gradient). For SyncBatchNorm.
  torch::Tensor allReduceSum(const torch::Tensor& t);
  // Copies rank 0's values into `tensors` on every rank (initial weights, buffers).
  void broadcast(const std::vector<torch::Tensor>& tensors);
  void barrier();

  struct Impl;  // opaque (c10d types stay out of this header)

 private:
  std::unique_ptr<Impl> m;
  int m_rank = 0, m_world = 1;
};

}  // namespace td::engine::train
