// Loading a torchvision / timm ResNet state_dict into the image encoder (NAVSIM's Transfuser starts its
// image branch from timm's ImageNet resnet34; shared/reference/navsim-pdms-transfuser.md §2).
#include "engine/train/pretrained_init.hpp"

#include <torch/torch.h>

#include <map>
#include <sstream>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/model/backbone.hpp"
#include "engine/runtime/checkpoint.hpp"
#include "engine/runtime/pickle_fix.hpp"

namespace td::engine::train {

namespace {
std::string firstLine(const std::string& s) { return s.substr(0, s.find('\n')); }

std::string joined(const std::vector<std::string>& v, size_t max = 8) {
  if (v.empty()) return "-";
  std::string s;
  for (size_t i = 0; i < v.size() && i < max; ++i) s += (i ? ", " : "") + v[i];
  if (v.size() > max) s += ", ... (" + std::to_string(v.size()) + ")";
  return s;
}
}  // namespace

InitReport loadImageEncoderInit(const std::string& file, model::ResNetImpl& encoder) {
  InitReport rep;
  rep.file = file;
  // The same reader as runtime::loadPythonStateDict: torch.save's zip, the OrderedDict's _metadata dropped.
  const std::string bytes = readFile(file);
  c10::IValue iv;
  try {
    iv = runtime::loadTorchSavedDict(std::vector<char>(bytes.begin(), bytes.end()));
  } catch (const c10::Error& e) {
    throw InputError(file, "not a readable torch.save file: " + firstLine(e.what_without_backtrace()));
  } catch (const std::exception& e) {
    throw InputError(file, std::string("not a readable torch.save file: ") + e.what());
  }
  if (!iv.isGenericDict()) throw InputError(file, "torch.save file does not hold a dict of tensors (a state_dict)");
  std::map<std::string, torch::Tensor> have;
  for (const auto& kv : iv.toGenericDict()) {
    if (!kv.key().isString() || !kv.value().isTensor())
      throw InputError(file, "state_dict entries must be name -> tensor");
    have[kv.key().toStringRef()] = kv.value().toTensor();
  }
  // nn.DataParallel / DDP wrappers save every key as "module.<name>".
  bool wrapped = !have.empty();
  for (const auto& kv : have) wrapped = wrapped && kv.first.rfind("module.", 0) == 0;
  if (wrapped) {
    std::map<std::string, torch::Tensor> bare;
    for (auto& kv : have) bare[kv.first.substr(7)] = kv.second;
    have.swap(bare);
  }

  std::vector<std::pair<std::string, torch::Tensor>> targets;
  for (auto& p : encoder.named_parameters(true)) targets.emplace_back(p.key(), p.value());
  for (auto& b : encoder.named_buffers(true)) targets.emplace_back(b.key(), b.value());
  rep.encoderTensors = targets.size();
  torch::NoGradGuard ng;
  for (auto& [name, dst] : targets) {
    auto it = have.find(name);
    if (it == have.end()) {
      rep.missing.push_back(name);
      continue;
    }
    const torch::Tensor& src = it->second;
    if (src.sizes() != dst.sizes())
      throw InputError(file, "'" + name + "' has shape " + runtime::shapeString(src.sizes()) + " in the file but the image encoder's is " +
                                 runtime::shapeString(dst.sizes()) +
                                 " (the config's backbone is not this file's ResNet: channels/blocks differ)");
    if (src.is_floating_point() != dst.is_floating_point())
      throw InputError(file, "'" + name + "' is " + std::string(c10::toString(src.scalar_type())) + " in the file, the encoder's is " +
                                 c10::toString(dst.scalar_type()));
    dst.copy_(src.to(dst.device(), dst.scalar_type()));
    rep.matched.push_back(name);
    have.erase(it);
  }
  for (const auto& kv : have) rep.unexpected.push_back(kv.first);
  if (rep.matched.empty())
    throw InputError(file, "no tensor name matches the image encoder (expected torchvision/timm ResNet names such as "
                           "conv1.weight, bn1.running_mean, layer1.0.conv1.weight; the file has " +
                               joined(rep.unexpected, 4) + ")");
  return rep;
}

std::string describe(const InitReport& r) {
  std::ostringstream o;
  o << "matched " << r.matched.size() << " of the image encoder's " << r.encoderTensors << " tensors; missing (kept as "
    << "initialised): " << joined(r.missing) << "; unexpected (ignored): " << joined(r.unexpected);
  return o.str();
}

}  // namespace td::engine::train
