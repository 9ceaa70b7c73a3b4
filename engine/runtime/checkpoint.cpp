// Checkpoint save/load with precise errors; never crashes on a truncated or foreign file.
#include "engine/runtime/checkpoint.hpp"

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/runtime/pickle_fix.hpp"

namespace td::engine::runtime {
namespace fs = std::filesystem;

namespace {
std::string shapeStr(c10::IntArrayRef s) {
  std::ostringstream o;
  o << "[";
  for (size_t i = 0; i < s.size(); ++i) o << (i ? ", " : "") << s[i];
  o << "]";
  return o.str();
}
std::string firstLine(const std::string& s) { return s.substr(0, s.find('\n')); }

void loadArchive(const std::string& path, torch::serialize::InputArchive& ar) {
  if (!fs::exists(path)) throw InputError(path, "no such checkpoint file");
  try {
    ar.load_from(path);
  } catch (const c10::Error& e) {
    throw InputError(path, "not a readable TrajDiff checkpoint (truncated or corrupt?): " +
                               firstLine(e.what_without_backtrace()));
  }
  c10::IValue fmt;
  if (!ar.try_read("format", fmt) || !fmt.isString() || fmt.toStringRef() != kCheckpointFormat)
    throw InputError(path, std::string("not a TrajDiff checkpoint (missing format tag '") +
                               kCheckpointFormat + "')");
}
}  // namespace

void saveCheckpoint(const std::string& path, const torch::nn::Module& module,
                    const model::ModelConfig& cfg, const CheckpointMeta& meta) {
  torch::serialize::OutputArchive ar;
  ar.write("format", c10::IValue(std::string(kCheckpointFormat)));
  nlohmann::json jc = cfg;
  ar.write("config_json", c10::IValue(jc.dump()));
  nlohmann::json jm = {{"version", meta.version}, {"step", meta.step}, {"dataset_id", meta.datasetId},
                       {"extra", meta.extra}};
  ar.write("meta_json", c10::IValue(jm.dump()));
  torch::serialize::OutputArchive weights;
  for (const auto& p : module.named_parameters(true))
    weights.write(p.key(), p.value().detach().to(torch::kCPU));
  for (const auto& b : module.named_buffers(true))
    weights.write(b.key(), b.value().detach().to(torch::kCPU), /*is_buffer=*/true);
  ar.write("weights", weights);
  writeFileAtomicWith(path, [&](const std::string& tmp) {
    try {
      ar.save_to(tmp);
    } catch (const c10::Error& e) {
      throw InputError(tmp, "cannot write checkpoint: " + firstLine(e.what_without_backtrace()));
    }
  });
}

CheckpointInfo readCheckpointInfo(const std::string& path) {
  torch::serialize::InputArchive ar;
  loadArchive(path, ar);
  CheckpointInfo info;
  c10::IValue v;
  try {
    if (!ar.try_read("config_json", v) || !v.isString()) throw InputError(path, "checkpoint has no config");
    info.config = nlohmann::json::parse(v.toStringRef()).get<model::ModelConfig>();
    info.config.validate();
    if (ar.try_read("meta_json", v) && v.isString()) {
      auto j = nlohmann::json::parse(v.toStringRef());
      info.meta.version = j.value("version", "");
      info.meta.step = j.value("step", int64_t(0));
      info.meta.datasetId = j.value("dataset_id", "");
      if (j.contains("extra")) info.meta.extra = j["extra"];
    }
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path, std::string("checkpoint config is invalid: ") + e.what());
  }
  return info;
}

void assignStateDict(const std::string& source,
                     const std::vector<std::pair<std::string, torch::Tensor>>& tensors,
                     torch::nn::Module& module) {
  std::map<std::string, torch::Tensor> have(tensors.begin(), tensors.end());
  torch::NoGradGuard ng;
  auto assign = [&](const std::string& name, torch::Tensor& dst) {
    auto it = have.find(name);
    if (it == have.end()) throw InputError(source, "missing parameter '" + name + "' (model expects " + shapeStr(dst.sizes()) + ")");
    const auto& src = it->second;
    if (src.sizes() != dst.sizes())
      throw InputError(source, "parameter '" + name + "' has shape " + shapeStr(src.sizes()) +
                                   " in the file but the model expects " + shapeStr(dst.sizes()) +
                                   " (checkpoint and config do not match)");
    dst.copy_(src.to(dst.device(), dst.scalar_type()));
    have.erase(it);
  };
  for (auto& p : module.named_parameters(true)) assign(p.key(), p.value());
  for (auto& b : module.named_buffers(true)) assign(b.key(), b.value());
  if (!have.empty())
    throw InputError(source, "unexpected parameter '" + have.begin()->first + "' " +
                                 shapeStr(have.begin()->second.sizes()) +
                                 " not in the model (checkpoint and config do not match)");
}

void loadCheckpointWeights(const std::string& path, torch::nn::Module& module) {
  torch::serialize::InputArchive ar;
  loadArchive(path, ar);
  torch::serialize::InputArchive w;
  if (!ar.try_read("weights", w)) throw InputError(path, "checkpoint has no weights");
  std::vector<std::pair<std::string, torch::Tensor>> tensors;
  try {
    for (const auto& k : w.keys()) {
      torch::Tensor t;
      bool buffer = !w.try_read(k, t, false);
      if (buffer && !w.try_read(k, t, true)) continue;
      tensors.emplace_back(k, t);
    }
  } catch (const c10::Error& e) {
    throw InputError(path, "corrupt weights: " + firstLine(e.what_without_backtrace()));
  }
  assignStateDict(path, tensors, module);
}

void loadPythonStateDict(const std::string& path, torch::nn::Module& module) {
  std::string bytes = readFile(path);
  std::vector<char> data(bytes.begin(), bytes.end());
  c10::IValue iv;
  try {
    iv = loadTorchSavedDict(data);
  } catch (const c10::Error& e) {
    throw InputError(path, "not a readable torch.save file: " + firstLine(e.what_without_backtrace()));
  } catch (const std::exception& e) {
    throw InputError(path, std::string("not a readable torch.save file: ") + e.what());
  }
  if (!iv.isGenericDict()) throw InputError(path, "torch.save file does not hold a dict of tensors");
  std::vector<std::pair<std::string, torch::Tensor>> tensors;
  for (const auto& kv : iv.toGenericDict()) {
    if (!kv.key().isString() || !kv.value().isTensor())
      throw InputError(path, "state_dict entries must be name -> tensor");
    tensors.emplace_back(kv.key().toStringRef(), kv.value().toTensor());
  }
  assignStateDict(path, tensors, module);
}

}  // namespace td::engine::runtime
