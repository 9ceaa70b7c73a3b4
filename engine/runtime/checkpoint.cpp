// Checkpoint save/load: data-only ZIP archives with a JSON manifest and SHA-256 per tensor; legacy
// LibTorch archives and Python state_dicts through the restricted unpickler. No file is ever handed to
// TorchScript, so nothing in a file can run.
#include "engine/runtime/checkpoint.hpp"

#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/runtime/pickle_reader.hpp"
#include "engine/runtime/sha256.hpp"
#include "engine/runtime/zip_archive.hpp"

namespace td::engine::runtime {
namespace fs = std::filesystem;
using nlohmann::json;

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "checkpoint tensors are stored little-endian; this reader copies bytes as they are"
#endif

std::string shapeString(c10::IntArrayRef s) {
  std::ostringstream o;
  o << "[";
  for (size_t i = 0; i < s.size(); ++i) o << (i ? ", " : "") << s[i];
  o << "]";
  return o.str();
}

namespace {

struct DtypeName {
  const char* name;
  c10::ScalarType type;
};
constexpr DtypeName kDtypes[] = {
    {"float32", c10::kFloat}, {"float64", c10::kDouble}, {"float16", c10::kHalf}, {"bfloat16", c10::kBFloat16},
    {"int64", c10::kLong},    {"int32", c10::kInt},      {"int16", c10::kShort},  {"int8", c10::kChar},
    {"uint8", c10::kByte},    {"bool", c10::kBool},
};
const char* dtypeName(c10::ScalarType t) {
  for (const auto& d : kDtypes)
    if (d.type == t) return d.name;
  return nullptr;
}
bool dtypeFromName(const std::string& n, c10::ScalarType& out) {
  for (const auto& d : kDtypes)
    if (n == d.name) return out = d.type, true;
  return false;
}

// Product of `shape` with overflow and sign checks; false when not representable.
bool elementCount(const std::vector<int64_t>& shape, int64_t& n) {
  n = 1;
  for (int64_t d : shape) {
    if (d < 0 || (d > 0 && n > std::numeric_limits<int64_t>::max() / d)) return false;
    n *= d;
  }
  return true;
}

// A tensor of `dtype` and `shape` from `bytes` (copied, so alignment does not matter). Refuses
// non-finite floats and bool bytes other than 0/1, naming the tensor.
torch::Tensor tensorFromBytes(const std::string& file, const std::string& name, c10::ScalarType dtype,
                              const std::vector<int64_t>& shape, const char* bytes, size_t size) {
  torch::Tensor t;
  try {
    t = torch::empty(shape, torch::TensorOptions().dtype(dtype));
  } catch (const c10::Error& e) {
    throw InputError(file, "tensor '" + name + "' has an invalid shape " + shapeString(shape));
  }
  if (size != t.nbytes())
    throw InputError(file, "tensor '" + name + "' has " + std::to_string(size) + " bytes, its shape needs " +
                               std::to_string(t.nbytes()));
  if (size) std::memcpy(t.data_ptr(), bytes, size);
  if (dtype == c10::kBool) {
    for (size_t i = 0; i < size; ++i)
      if (uint8_t(bytes[i]) > 1) throw InputError(file, "tensor '" + name + "' holds a bool that is neither 0 nor 1");
  } else if (t.is_floating_point() && t.numel() > 0 && !torch::isfinite(t).all().item<bool>()) {
    const int64_t bad = (~torch::isfinite(t)).sum().item<int64_t>();
    throw InputError(file, "tensor '" + name + "' holds " + std::to_string(bad) +
                               " non-finite values (NaN or Inf): refusing the weights");
  }
  return t;
}

// ---- the v2 archive ----
json parseManifest(const ZipReader& zip) {
  const ZipEntry* e = zip.find("manifest.json");
  if (!e) throw InputError(zip.file(), "archive has no manifest.json");
  if (e->size > (64u << 20)) throw InputError(zip.file(), "manifest.json is larger than 64 MB");
  try {
    json m = json::parse(zip.read(*e));
    if (!m.is_object()) throw InputError(zip.file(), "manifest.json is not a JSON object");
    return m;
  } catch (const json::exception& ex) {
    throw InputError(zip.file(), std::string("manifest.json is not valid JSON: ") + ex.what());
  }
}

NamedTensors manifestTensors(const ZipReader& zip, const json& m) {
  const std::string& file = zip.file();
  if (!m.contains("tensors") || !m["tensors"].is_array()) throw InputError(file, "manifest.json has no 'tensors' list");
  NamedTensors out;
  std::set<std::string> seen;
  for (const auto& t : m["tensors"]) {
    try {
      const std::string name = t.at("name").get<std::string>();
      if (name.empty() || !seen.insert(name).second) throw InputError(file, "tensor name '" + name + "' is empty or repeated");
      c10::ScalarType dtype;
      if (!dtypeFromName(t.at("dtype").get<std::string>(), dtype))
        throw InputError(file, "tensor '" + name + "' has unknown dtype '" + t.at("dtype").get<std::string>() + "'");
      std::vector<int64_t> shape;
      for (const auto& d : t.at("shape")) {
        if (!d.is_number_integer()) throw InputError(file, "tensor '" + name + "' has a non-integer dimension");
        shape.push_back(d.get<int64_t>());
      }
      int64_t numel = 0;
      if (shape.size() > 16 || !elementCount(shape, numel))
        throw InputError(file, "tensor '" + name + "' has an invalid shape");
      const ZipEntry* e = zip.find(t.at("entry").get<std::string>());
      if (!e) throw InputError(file, "tensor '" + name + "': entry '" + t.at("entry").get<std::string>() + "' is missing");
      const uint64_t esize = uint64_t(c10::elementSize(dtype));
      const uint64_t want = uint64_t(numel) <= e->size / esize ? uint64_t(numel) * esize : ~uint64_t(0);
      if (e->size != want)
        throw InputError(file, "tensor '" + name + "' entry has " + std::to_string(e->size) + " bytes, shape " +
                                   shapeString(shape) + " needs " + std::to_string(want) + " (truncated or corrupt)");
      const std::string bytes = zip.read(*e);
      if (sha256Hex(bytes) != t.at("sha256").get<std::string>())
        throw InputError(file, "tensor '" + name + "' fails its SHA-256 check (corrupt or altered file)");
      out.emplace_back(name, tensorFromBytes(file, name, dtype, shape, bytes.data(), bytes.size()));
    } catch (const json::exception& ex) {
      throw InputError(file, std::string("manifest.json has a malformed tensor entry: ") + ex.what());
    }
  }
  return out;
}

// ---- LibTorch archives and torch.save files (zip with PREFIX/data.pkl and PREFIX/data/KEY) ----
std::string picklePrefix(const ZipReader& zip) {
  for (const auto& e : zip.entries()) {
    const size_t slash = e.name.find('/');
    if (slash != std::string::npos && e.name.compare(slash, std::string::npos, "/data.pkl") == 0)
      return e.name.substr(0, slash + 1);
  }
  if (zip.find("data.pkl")) return "";
  return "-";
}

pickle::Document parsePickle(const ZipReader& zip, const std::string& prefix, bool torchScript) {
  try {
    pickle::Options o;
    o.allowTorchScriptObjects = torchScript;
    const std::string p = zip.read(prefix + "data.pkl");
    return pickle::parse(p, o);
  } catch (const InputError&) {
    throw;
  } catch (const Error& e) {
    throw InputError(zip.file(), std::string(prefix + "data.pkl: ") + e.what());
  }
}

torch::Tensor materialise(const ZipReader& zip, const std::string& prefix, const pickle::Document& doc,
                          const pickle::Value& v, const std::string& name, std::map<std::string, std::string>& cache) {
  const std::string& file = zip.file();
  if (v.kind != pickle::Kind::Tensor) throw InputError(file, "entry '" + name + "' is not a tensor");
  const pickle::Value& st = doc.at(v.items.at(0));
  c10::ScalarType dtype;
  if (!dtypeFromName(st.dtype, dtype)) throw InputError(file, "tensor '" + name + "' has an unsupported storage type");
  const int64_t nd = v.ndim(), offset = v.ints[0];
  const std::vector<int64_t> sizes(v.ints.begin() + 1, v.ints.begin() + 1 + nd),
      strides(v.ints.begin() + 1 + nd, v.ints.end());
  const std::string record = prefix + "data/" + st.s;
  auto it = cache.find(record);
  if (it == cache.end()) {
    if (!zip.find(record)) throw InputError(file, "tensor '" + name + "': storage record '" + record + "' is missing");
    it = cache.emplace(record, zip.read(record)).first;
  }
  const std::string& bytes = it->second;
  const int64_t esize = int64_t(c10::elementSize(dtype));
  if (st.i > int64_t(bytes.size()) / esize)
    throw InputError(file, "tensor '" + name + "': storage '" + record + "' is shorter than declared (truncated?)");
  // A view may not hold more elements than its storage (stride-0 broadcasts are not weights), and the
  // highest element it reaches must lie inside the storage (overflow-checked).
  int64_t numel = 0;
  if (!elementCount(sizes, numel) || offset < 0) throw InputError(file, "tensor '" + name + "' has an invalid size");
  if (numel > st.i) throw InputError(file, "tensor '" + name + "' has more elements than its storage");
  int64_t last = offset;
  for (int64_t i = 0; i < nd && numel > 0; ++i) {
    int64_t reach = 0;
    if (strides[size_t(i)] < 0 || __builtin_mul_overflow(sizes[size_t(i)] - 1, strides[size_t(i)], &reach) ||
        __builtin_add_overflow(last, reach, &last))
      throw InputError(file, "tensor '" + name + "' has an invalid stride");
  }
  if (numel > 0 && last >= st.i) throw InputError(file, "tensor '" + name + "' reaches past the end of its storage");
  torch::Tensor storage = tensorFromBytes(file, name, dtype, {st.i}, bytes.data(), size_t(st.i * esize));
  try {
    if (numel == 0) return torch::empty(sizes, torch::TensorOptions().dtype(dtype));
    return storage.as_strided(sizes, strides, offset).contiguous().clone();
  } catch (const c10::Error& e) {
    throw InputError(file, "tensor '" + name + "' has an invalid view of its storage");
  }
}

// name -> tensor pairs of a string-keyed dict (state_dict, the `weights` module's attributes).
NamedTensors tensorDict(const ZipReader& zip, const std::string& prefix, const pickle::Document& doc,
                        const pickle::Value& dict, const std::string& what) {
  const pickle::Value* d = &dict;
  if (d->kind == pickle::Kind::Object) {
    if (d->items.empty()) throw InputError(zip.file(), what + " has no state");
    d = &doc.at(d->items[0]);
  }
  if (d->kind != pickle::Kind::Dict) throw InputError(zip.file(), what + " is not a dict of tensors");
  NamedTensors out;
  std::set<std::string> seen;
  std::map<std::string, std::string> cache;
  for (size_t i = 0; i + 1 < d->items.size(); i += 2) {
    const pickle::Value& k = doc.at(d->items[i]);
    if (k.kind != pickle::Kind::Str) throw InputError(zip.file(), what + " has a key that is not a string");
    if (!seen.insert(k.s).second) throw InputError(zip.file(), what + " repeats the key '" + k.s + "'");
    out.emplace_back(k.s, materialise(zip, prefix, doc, doc.at(d->items[i + 1]), k.s, cache));
  }
  return out;
}

std::string stringAttr(const ZipReader& zip, const pickle::Document& doc, const pickle::Value& obj, const std::string& key) {
  const pickle::Value* v = doc.get(obj, key);
  if (!v || v->kind != pickle::Kind::Str) throw InputError(zip.file(), "checkpoint has no '" + key + "'");
  return v->s;
}

// A LibTorch module archive must be data: the code/ folder may declare classes and attributes only.
void refuseCode(const ZipReader& zip, const std::string& prefix) {
  for (const auto& e : zip.entries()) {
    if (e.name.rfind(prefix + "code/", 0) != 0 || e.name.size() < 3 || e.name.compare(e.name.size() - 3, 3, ".py") != 0)
      continue;
    const std::string src = zip.read(e);
    if (src.find("def ") != std::string::npos) {
      // Name the method that TorchScript would run at load time when there is one.
      const size_t setstate = src.find("def __setstate__");
      const size_t at = setstate != std::string::npos ? setstate : src.find("def ");
      const std::string what = src.substr(at, src.find_first_of("(\n", at) - at);
      throw InputError(zip.file(), "refusing a checkpoint that carries code (" + e.name + ": '" + what +
                                       "'): checkpoints are loaded as data only, nothing in them is run");
    }
  }
}

struct Loaded {
  CheckpointInfo info;
  NamedTensors tensors;
};

void parseInfo(const std::string& file, const json& config, const json& meta, CheckpointInfo& info) {
  try {
    info.config = config.get<model::ModelConfig>();
    info.config.validate();
  } catch (const std::exception& e) {
    throw InputError(file, std::string("checkpoint config is invalid: ") + e.what());
  }
  try {
    if (!meta.is_object()) throw InputError(file, "checkpoint metadata is not an object");
    info.meta.version = meta.value("version", "");
    info.meta.step = meta.value("step", int64_t(0));
    info.meta.datasetId = meta.value("dataset_id", "");
    if (meta.contains("extra")) info.meta.extra = meta["extra"];
  } catch (const json::exception& e) {
    throw InputError(file, std::string("checkpoint metadata is invalid: ") + e.what());
  }
}

Loaded parseLoaded(std::string_view bytes, const std::string& path, bool withTensors) {
  const ZipReader zip(bytes, path);
  Loaded out;
  if (zip.find("manifest.json")) {
    const json m = parseManifest(zip);
    if (m.value("format", std::string()) != kCheckpointFormat)
      throw InputError(path, "not a TrajDiff checkpoint (manifest format is '" + m.value("format", std::string()) +
                                 "', expected '" + kCheckpointFormat + "')");
    parseInfo(path, m.contains("config") ? m["config"] : json(), m.contains("meta") ? m["meta"] : json::object(), out.info);
    out.info.format = kCheckpointFormat;
    if (withTensors) out.tensors = manifestTensors(zip, m);
    return out;
  }
  const std::string prefix = picklePrefix(zip);
  if (prefix == "-") throw InputError(path, "not a TrajDiff checkpoint (a ZIP without manifest.json or data.pkl)");
  refuseCode(zip, prefix);
  const pickle::Document doc = parsePickle(zip, prefix, /*torchScript=*/true);
  const pickle::Value& root = doc.rootValue();
  if (root.kind != pickle::Kind::Object) {
    throw InputError(path, std::string("not a TrajDiff checkpoint (missing format tag '") + kCheckpointFormat +
                               "'); a Python state_dict has no config: load it with loadPythonStateDict");
  }
  const pickle::Value* fmt = doc.get(root, "format");
  if (!fmt || fmt->kind != pickle::Kind::Str || fmt->s != kLegacyCheckpointFormat)
    throw InputError(path, std::string("not a TrajDiff checkpoint (missing format tag '") + kCheckpointFormat + "')");
  // Exactly the attributes saveCheckpoint v1 wrote: anything else is not ours.
  const pickle::Value& state = doc.at(root.items.at(0));
  for (size_t i = 0; i + 1 < state.items.size(); i += 2) {
    const std::string k = doc.at(state.items[i]).s;
    if (k != "format" && k != "config_json" && k != "meta_json" && k != "weights")
      throw InputError(path, "legacy checkpoint has an unexpected member '" + k + "'");
  }
  json config, meta = json::object();
  try {
    config = json::parse(stringAttr(zip, doc, root, "config_json"));
    if (const pickle::Value* m = doc.get(root, "meta_json"); m && m->kind == pickle::Kind::Str) meta = json::parse(m->s);
  } catch (const json::exception& e) {
    throw InputError(path, std::string("checkpoint config is not valid JSON: ") + e.what());
  }
  parseInfo(path, config, meta, out.info);
  out.info.format = kLegacyCheckpointFormat;
  if (withTensors) {
    const pickle::Value* w = doc.get(root, "weights");
    if (!w || w->kind != pickle::Kind::Object) throw InputError(path, "checkpoint has no weights");
    out.tensors = tensorDict(zip, prefix, doc, *w, "the checkpoint's weights");
  }
  return out;
}

Loaded loadCheckpoint(const std::string& path, bool withTensors) {
  if (!fs::exists(path)) throw InputError(path, "no such checkpoint file");
  if (fs::is_directory(path)) throw InputError(path, "is a folder, not a checkpoint file");
  const std::string bytes = readFile(path);
  return parseLoaded(bytes, path, withTensors);
}
}  // namespace

void parseCheckpoint(std::string_view bytes, const std::string& file, CheckpointInfo& info, NamedTensors* tensors) {
  Loaded l = parseLoaded(bytes, file, tensors != nullptr);
  info = std::move(l.info);
  if (tensors) *tensors = std::move(l.tensors);
}

// ---- the tensor archive ----

void writeTensorArchive(const std::string& path, const std::string& format, const json& header,
                        const NamedTensors& tensors) {
  json manifest = header;
  manifest["format"] = format;
  manifest["byte_order"] = "little";
  json list = json::array();
  ZipWriter zip(path);
  for (const auto& [name, value] : tensors) {
    const torch::Tensor t = value.detach().to(torch::kCPU).contiguous();
    const char* dt = dtypeName(t.scalar_type());
    if (!dt) throw InputError(path, "tensor '" + name + "' has a dtype the checkpoint format does not store");
    const std::string entry = "tensors/" + name;
    zip.add(entry, t.data_ptr(), t.nbytes());
    list.push_back({{"name", name}, {"dtype", dt}, {"shape", t.sizes().vec()}, {"entry", entry},
                    {"sha256", sha256Hex(t.data_ptr(), t.nbytes())}});
  }
  manifest["tensors"] = std::move(list);
  zip.add("manifest.json", manifest.dump(1) + "\n");
  zip.finish();
}

TensorArchive readTensorArchive(const std::string& path, const std::string& format, bool withTensors) {
  if (!fs::exists(path)) throw InputError(path, "no such file");
  const std::string bytes = readFile(path);
  const ZipReader zip(bytes, path);
  TensorArchive out;
  out.manifest = parseManifest(zip);
  if (out.manifest.value("format", std::string()) != format)
    throw InputError(path, "format is '" + out.manifest.value("format", std::string()) + "', expected '" + format + "'");
  if (withTensors) out.tensors = manifestTensors(zip, out.manifest);
  return out;
}

NamedTensors readTorchSaveTensors(std::string_view bytes, const std::string& file) {
  const ZipReader zip(bytes, file);
  const std::string prefix = picklePrefix(zip);
  if (prefix == "-") throw InputError(file, "not a zip-format torch.save file (no data.pkl)");
  const pickle::Document doc = parsePickle(zip, prefix, /*torchScript=*/false);
  return tensorDict(zip, prefix, doc, doc.rootValue(), "the torch.save file");
}

// ---- checkpoints ----

void saveCheckpoint(const std::string& path, const torch::nn::Module& module, const model::ModelConfig& cfg,
                    const CheckpointMeta& meta) {
  NamedTensors tensors;
  for (const auto& p : module.named_parameters(true)) tensors.emplace_back(p.key(), p.value());
  for (const auto& b : module.named_buffers(true)) tensors.emplace_back(b.key(), b.value());
  const json header = {{"config", json(cfg)},
                       {"meta", {{"version", meta.version}, {"step", meta.step}, {"dataset_id", meta.datasetId},
                                 {"extra", meta.extra}}}};
  writeFileAtomicWith(path, [&](const std::string& tmp) { writeTensorArchive(tmp, kCheckpointFormat, header, tensors); });
}

CheckpointInfo readCheckpointInfo(const std::string& path) { return loadCheckpoint(path, false).info; }

void assignStateDict(const std::string& source, const NamedTensors& tensors, torch::nn::Module& module) {
  std::map<std::string, torch::Tensor> have;
  for (const auto& [k, v] : tensors)
    if (!have.emplace(k, v).second) throw InputError(source, "parameter '" + k + "' appears twice");
  torch::NoGradGuard ng;
  auto assign = [&](const std::string& name, torch::Tensor& dst) {
    auto it = have.find(name);
    if (it == have.end())
      throw InputError(source, "missing parameter '" + name + "' (model expects " + shapeString(dst.sizes()) + ")");
    const auto& src = it->second;
    if (src.sizes() != dst.sizes())
      throw InputError(source, "parameter '" + name + "' has shape " + shapeString(src.sizes()) +
                                   " in the file but the model expects " + shapeString(dst.sizes()) +
                                   " (checkpoint and config do not match)");
    dst.copy_(src.to(dst.device(), dst.scalar_type()));
    have.erase(it);
  };
  for (auto& p : module.named_parameters(true)) assign(p.key(), p.value());
  for (auto& b : module.named_buffers(true)) assign(b.key(), b.value());
  if (!have.empty())
    throw InputError(source, "unexpected parameter '" + have.begin()->first + "' " +
                                 shapeString(have.begin()->second.sizes()) +
                                 " not in the model (checkpoint and config do not match)");
}

void loadCheckpointWeights(const std::string& path, torch::nn::Module& module) {
  auto loaded = loadCheckpoint(path, true);
  assignStateDict(path, loaded.tensors, module);
}

void loadPythonStateDict(const std::string& path, torch::nn::Module& module) {
  if (!fs::exists(path)) throw InputError(path, "no such file");
  const std::string bytes = readFile(path);
  assignStateDict(path, readTorchSaveTensors(bytes, path), module);
}

}  // namespace td::engine::runtime
