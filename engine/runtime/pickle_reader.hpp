// A restricted unpickler for PyTorch files (torch.save state_dicts, LibTorch archives' data.pkl): it
// builds a passive value tree and never calls anything. GLOBAL accepts only the names a tensor dict needs
// (torch._utils._rebuild_tensor_v2 / _rebuild_parameter, collections.OrderedDict, torch.*Storage and,
// for LibTorch archives, plain `__torch__.*` module classes); REDUCE, NEWOBJ and BUILD accept only those
// targets. Anything else is refused with the opcode, its byte offset and the name. Torch-free.
#pragma once
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace td::engine::runtime::pickle {

enum class Kind : uint8_t { None, Bool, Int, Float, Str, Bytes, Tuple, List, Dict, Global, Object, Storage, Tensor };

// One node. Containers hold indices into Document::values (so shared and even cyclic references cost
// nothing and nothing recurses on destruction).
struct Value {
  Kind kind = Kind::None;
  int64_t i = 0;       // Int, Bool; Storage: element count
  double f = 0;        // Float
  std::string s;       // Str, Bytes; Global: "module.name"; Object: class; Storage: key
  std::string dtype;   // Storage: "float32", "int64", …
  std::vector<uint32_t> items;  // Tuple/List elements; Dict: k0, v0, k1, v1…; Object: [state] once built;
                                // Tensor: [storage]
  std::vector<int64_t> ints;    // Tensor: storage offset, then sizes, then strides (ndim each)
  int64_t ndim() const { return ints.empty() ? 0 : int64_t((ints.size() - 1) / 2); }
};

struct Document {
  std::vector<Value> values;
  uint32_t root = 0;
  const Value& at(uint32_t i) const { return values.at(i); }
  const Value& rootValue() const { return values.at(root); }
  // Dict (or an Object's state dict) lookup by string key; nullptr when absent or not a string-keyed dict.
  const Value* get(const Value& dict, const std::string& key) const;
};

struct Options {
  bool allowTorchScriptObjects = false;  // `__torch__.*` classes via NEWOBJ + BUILD(dict) (LibTorch archives)
};

// Parses a whole pickle (protocols 2-5). Throws td::engine::Error("pickle: …").
Document parse(std::string_view pickle, const Options& opt = {});

// Element size of a storage dtype name ("float32" → 4); 0 for an unknown one.
int dtypeSize(const std::string& dtype);

}  // namespace td::engine::runtime::pickle
