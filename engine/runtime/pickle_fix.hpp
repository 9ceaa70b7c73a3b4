// torch.save'd dicts (state_dicts) as LibTorch values, read through the restricted unpickler
// (engine/runtime/pickle_reader.hpp: nothing in the file is called), plus a pickle opcode walker that
// strips the top-level object's trailing BUILD state.
#pragma once
#include <ATen/core/ivalue.h>

#include <string>
#include <vector>

namespace td::engine::runtime {

// Returns the file's dict of tensors as a GenericDict (name -> tensor). Throws InputError("torch.save").
c10::IValue loadTorchSavedDict(const std::vector<char>& zipBytes);

// The pickle without the top-level object's trailing `state BUILD` (unchanged when there is none).
// Throws td::engine::Error on an unknown opcode or a malformed/truncated pickle; every length is checked
// against the bytes that remain, so it always terminates.
std::string stripTopLevelBuild(const std::string& pickle);

}  // namespace td::engine::runtime
