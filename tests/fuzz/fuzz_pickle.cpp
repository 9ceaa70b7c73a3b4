// libFuzzer target: arbitrary bytes into the restricted unpickler (engine/runtime/pickle_reader), with
// and without LibTorch-archive classes allowed, then a walk over every node of what it built (dict
// lookups, tensor metadata, storage dtypes), and into stripTopLevelBuild (the opcode walker that strips
// a top-level BUILD). Any exception other than td::engine::Error (the reader's clear refusal), any crash,
// hang or out-of-bounds access is a bug. Seeds: tests/fuzz/corpus/fuzz_pickle/; build: fuzz_pickle.cmake.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "engine/core/error.hpp"
#include "engine/runtime/pickle_fix.hpp"
#include "engine/runtime/pickle_reader.hpp"

namespace {
namespace pk = td::engine::runtime::pickle;

// Touches every node as a consumer of the document would: indices must be in range, tensor metadata
// consistent with ndim, dict lookups safe on any kind of value.
size_t walk(const pk::Document& doc) {
  size_t n = 0;
  for (const pk::Value& v : doc.values) {
    for (uint32_t i : v.items) n += size_t(doc.at(i).kind);
    if (v.kind == pk::Kind::Tensor) n += size_t(v.ndim());
    if (v.kind == pk::Kind::Storage) n += size_t(pk::dtypeSize(v.dtype));
    if (v.kind == pk::Kind::Dict || v.kind == pk::Kind::Object) n += doc.get(v, "weight") != nullptr;
  }
  n += size_t(doc.rootValue().kind);
  return n;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  volatile size_t sink = 0;
  for (bool torchScript : {false, true}) {
    try {
      pk::Options o;
      o.allowTorchScriptObjects = torchScript;
      sink = sink + walk(pk::parse(bytes, o));
    } catch (const td::engine::Error&) {
    }
  }
  try {
    const std::string stripped = td::engine::runtime::stripTopLevelBuild(std::string(bytes));
    // Stripping never grows a pickle.
    if (stripped.size() > size) __builtin_trap();
  } catch (const td::engine::Error&) {
  }
  (void)sink;
  return 0;
}
