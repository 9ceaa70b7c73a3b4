// `trajdiff info`: build information and, with --config or --ckpt, the model's parameter counts.
#include <torch/torch.h>

#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "engine/core/allocator.hpp"
#include "engine/core/blas_threads.hpp"
#include "engine/model/fast_ops.hpp"
#include "engine/model/trajdiff.hpp"
#include "engine/runtime/checkpoint.hpp"

namespace td::app {
using namespace td::engine;

int cmdInfo(int argc, char** argv) {
  Args args(argc, argv, 1, {"json"});
  if (args.help()) {
    std::cout << "usage: trajdiff info [--config paper|small|tiny|FILE.json | --ckpt FILE] [--json]\n"
                 "  Prints the build (LibTorch, threads, CUDA) and, with a config or checkpoint, the\n"
                 "  parameter count in total and per module. --json prints one JSON object on stdout.\n";
    return 0;
  }
  args.allowOnly({"config", "json", "ckpt"});
  nlohmann::json j;
  j["version"] = "0.1.0";
  j["torch_version"] = std::to_string(TORCH_VERSION_MAJOR) + "." + std::to_string(TORCH_VERSION_MINOR) +
                       "." + std::to_string(TORCH_VERSION_PATCH);
  j["threads"] = at::get_num_threads();
  j["blas"] = engine::blasDescription();
  j["allocator"] = engine::allocatorDescription();
  // How inference linear layers run (engine/model/fast_ops.hpp).
  switch (model::ops::linearBackend()) {
    case model::ops::LinearBackend::Packed:
      j["inference_linear"] = std::string("packed-gemm-") + model::ops::packedGemmIsa();
      break;
    case model::ops::LinearBackend::Dnnl: j["inference_linear"] = "onednn-split"; break;
    case model::ops::LinearBackend::Split: j["inference_linear"] = "blas-split"; break;
    case model::ops::LinearBackend::Plain: j["inference_linear"] = "libtorch"; break;
  }
  // The kernel `--precision bf16` runs (none: bf16 falls back to float products).
  j["bf16_gemm"] = model::ops::linearBackend() == model::ops::LinearBackend::Packed ? model::ops::bf16GemmKernel()
                                                                                   : "none";
  j["cuda_available"] = torch::cuda::is_available();
  model::ModelConfig cfg;
  bool haveModel = false;
  if (args.has("ckpt")) {
    auto info = runtime::readCheckpointInfo(args.get("ckpt"));
    cfg = info.config;
    j["checkpoint"] = {{"step", info.meta.step}, {"dataset_id", info.meta.datasetId},
                       {"version", info.meta.version}};
    // What chose a best*.ckpt: the validation loss (best.ckpt) or the validation PDMS (best_pdms.ckpt).
    for (const char* k : {"val_loss", "val_pdms", "val_pdms_scenes"})
      if (info.meta.extra.is_object() && info.meta.extra.contains(k)) j["checkpoint"][k] = info.meta.extra.at(k);
    haveModel = true;
  } else if (args.has("config")) {
    cfg = model::loadModelConfig(args.get("config"));
    haveModel = true;
  }
  if (haveModel) {
    std::map<std::string, int64_t> br;
    if (cfg.variant == "ego_mlp")
      br = model::parameterBreakdown(*model::EgoMlp(cfg));
    else
      br = model::parameterBreakdown(*model::TrajDiff(cfg));
    j["config"] = cfg.name;
    j["variant"] = cfg.variant;
    j["parameters"] = br["total"];
    br.erase("total");
    j["modules"] = br;
    j["config_full"] = cfg;
  }
  if (args.has("json")) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::cout << "trajdiff " << j["version"].get<std::string>() << "  (LibTorch " << j["torch_version"].get<std::string>()
            << ", " << j["threads"] << " threads"
            << (j["blas"].get<std::string>().empty() ? "" : ", " + j["blas"].get<std::string>())
            << ", inference linear " << j["inference_linear"].get<std::string>() << ", bf16 "
            << j["bf16_gemm"].get<std::string>() << ", CUDA " << (j["cuda_available"].get<bool>() ? "yes" : "no") << ")\n";
  if (j.contains("checkpoint")) {
    const auto& c = j["checkpoint"];
    std::cout << "checkpoint: step " << c["step"].get<int64_t>();
    if (c.contains("val_loss")) std::cout << ", validation loss " << c["val_loss"].dump();
    if (c.contains("val_pdms"))
      std::cout << ", validation PDMS " << c["val_pdms"].dump() << " on " << c.value("val_pdms_scenes", 0) << " scenes";
    std::cout << "\n";
  }
  if (haveModel) {
    std::cout << "config " << cfg.name << " (" << cfg.variant << "): " << j["parameters"].get<int64_t>()
              << " parameters (" << std::fixed << std::setprecision(2) << j["parameters"].get<int64_t>() / 1e6
              << " M)\n";
    for (auto& kv : j["modules"].items())
      std::cout << "  " << std::left << std::setw(28) << kv.key() << std::right << std::setw(12)
                << kv.value().get<int64_t>() << "\n";
  }
  return 0;
}

}  // namespace td::app
