// TrajDiff checkpoints, data only: a ZIP holding manifest.json (format, config, metadata, and per tensor its
// name, dtype, shape, entry and SHA-256) and one raw little-endian entry per tensor (docs/model.md
// "Checkpoints"). Loading never runs code from the file. Also reads, through a restricted unpickler,
// today's LibTorch-archive checkpoints (trajdiff-checkpoint-v1) and Python `state_dict` files.
#pragma once
#include <torch/torch.h>

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "engine/model/config.hpp"

namespace td::engine::runtime {

constexpr const char* kCheckpointFormat = "trajdiff-checkpoint-v2";        // what saveCheckpoint writes
constexpr const char* kLegacyCheckpointFormat = "trajdiff-checkpoint-v1";  // LibTorch archive, read only

struct CheckpointMeta {
  std::string version = "0.1.0";  // software version that wrote it
  int64_t step = 0;               // training step
  std::string datasetId;          // dataset it was trained on
  nlohmann::json extra = nlohmann::json::object();  // free-form (command line, epoch, scores…)
};

struct CheckpointInfo {
  model::ModelConfig config;
  CheckpointMeta meta;
  std::string format;  // kCheckpointFormat or kLegacyCheckpointFormat
};

using NamedTensors = std::vector<std::pair<std::string, torch::Tensor>>;

// "[2, 3]": a tensor shape as error messages print it.
std::string shapeString(c10::IntArrayRef shape);

// Writes atomically (temp file + fsync + rename). `module` is TrajDiff or EgoMlp. Throws InputError
// naming the file (disk full, …); the previous file at `path`, if any, is then left untouched.
void saveCheckpoint(const std::string& path, const torch::nn::Module& module,
                    const model::ModelConfig& cfg, const CheckpointMeta& meta);

// Reads only the config (validated) and metadata; throws InputError naming the file for a corrupt,
// foreign or code-carrying file.
CheckpointInfo readCheckpointInfo(const std::string& path);

// Loads the weights into `module` (built from some config): every tensor's SHA-256 (v2) or CRC-32 (v1)
// is verified and non-finite values are refused naming the tensor. Fails with the first mismatching
// parameter and both shapes, a missing parameter, or an unexpected one.
void loadCheckpointWeights(const std::string& path, torch::nn::Module& module);

// Loads a Python state_dict saved with torch.save(model.state_dict(), f) (or a plain dict of tensors)
// whose names match ours, through the restricted unpickler. Same strictness as loadCheckpointWeights.
void loadPythonStateDict(const std::string& path, torch::nn::Module& module);

// Copies `tensors` (name -> tensor) into the module's parameters and buffers, strictly.
void assignStateDict(const std::string& source, const NamedTensors& tensors, torch::nn::Module& module);

// The checkpoint reader on bytes in memory (what the file functions above use; the fuzz target's entry):
// fills `info` and, when `tensors` is given, the verified tensors. Throws InputError naming `file`.
void parseCheckpoint(std::string_view bytes, const std::string& file, CheckpointInfo& info, NamedTensors* tensors);

// ---- the data-only tensor archive (also used for the trainer's state) ----

// Writes `path` (which must not exist) as a ZIP: manifest.json = `header` plus "format", "byte_order" and
// "tensors", then tensors/<name> entries. Not atomic by itself; throws InputError naming `path`.
void writeTensorArchive(const std::string& path, const std::string& format, const nlohmann::json& header,
                        const NamedTensors& tensors);

struct TensorArchive {
  nlohmann::json manifest;  // as stored, "tensors" included
  NamedTensors tensors;     // empty unless requested
};
// Reads an archive written by writeTensorArchive whose format is `format`; with `withTensors`, every
// tensor is checksum-verified and checked finite.
TensorArchive readTensorArchive(const std::string& path, const std::string& format, bool withTensors);

// The tensors of a zip-format torch.save file holding a dict of tensors (state_dict), via the restricted
// unpickler. `file` names the source in errors.
NamedTensors readTorchSaveTensors(std::string_view zipBytes, const std::string& file);

}  // namespace td::engine::runtime
