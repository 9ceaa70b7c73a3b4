// libFuzzer target: arbitrary bytes into the checkpoint reader (ZIP, manifest JSON, SHA-256, config
// validation, the restricted unpickler for LibTorch archives and torch.save files, tensor views).
// Any exception other than td::engine::Error (the reader's clear refusal), any crash, hang or
// out-of-bounds access is a bug. Seeds: tests/fuzz/corpus/fuzz_checkpoint/; build: fuzz_checkpoint.cmake.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "engine/core/error.hpp"
#include "engine/runtime/checkpoint.hpp"
#include "engine/runtime/pickle_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  namespace rt = td::engine::runtime;
  try {
    rt::CheckpointInfo info;
    rt::NamedTensors tensors;
    rt::parseCheckpoint(bytes, "fuzz.ckpt", info, &tensors);
  } catch (const td::engine::Error&) {
  }
  try {
    (void)rt::readTorchSaveTensors(bytes, "fuzz.pt");
  } catch (const td::engine::Error&) {
  }
  // The bytes as a bare pickle too (data.pkl of a LibTorch archive).
  try {
    rt::pickle::Options o;
    o.allowTorchScriptObjects = true;
    (void)rt::pickle::parse(bytes, o);
  } catch (const td::engine::Error&) {
  }
  return 0;
}
