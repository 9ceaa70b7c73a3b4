// TrajDiff checkpoints: one LibTorch archive with the weights (parameters and buffers by PyTorch-style
// name), the full config, the normalisation and metadata. Also loads Python `state_dict` files.
#pragma once
#include <torch/torch.h>

#include <nlohmann/json.hpp>
#include <string>

#include "engine/model/config.hpp"

namespace td::engine::runtime {

constexpr const char* kCheckpointFormat = "trajdiff-checkpoint-v1";

struct CheckpointMeta {
  std::string version = "0.1.0";  // software version that wrote it
  int64_t step = 0;               // training step
  std::string datasetId;          // dataset it was trained on
  nlohmann::json extra = nlohmann::json::object();  // free-form (command line, epoch, scores…)
};

struct CheckpointInfo {
  model::ModelConfig config;
  CheckpointMeta meta;
};

// Writes atomically (temp file + rename). `module` is TrajDiff or EgoMlp.
void saveCheckpoint(const std::string& path, const torch::nn::Module& module,
                    const model::ModelConfig& cfg, const CheckpointMeta& meta);

// Reads only the config and metadata; throws InputError naming the file for a corrupt/foreign file.
CheckpointInfo readCheckpointInfo(const std::string& path);

// Loads the weights into `module` (built from some config). Fails with the first mismatching parameter
// and both shapes, a missing parameter, or an unexpected one.
void loadCheckpointWeights(const std::string& path, torch::nn::Module& module);

// Loads a Python state_dict saved with torch.save(model.state_dict(), f) (or a plain dict of tensors)
// whose names match ours. Same strictness and error messages as loadCheckpointWeights.
void loadPythonStateDict(const std::string& path, torch::nn::Module& module);

// Copies `tensors` (name -> tensor) into the module's parameters and buffers, strictly.
void assignStateDict(const std::string& source, const std::vector<std::pair<std::string, torch::Tensor>>& tensors,
                     torch::nn::Module& module);

}  // namespace td::engine::runtime
