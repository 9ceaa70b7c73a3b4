// Reads a torch.save'd dict (state_dict) in C++. The default `torch.save(model.state_dict(), f)` pickles
// an OrderedDict followed by a BUILD of its `_metadata`, which LibTorch's unpickler rejects ("Expected
// GenericDict but got None"); we drop that trailing state from data.pkl and unpickle the rest.
#pragma once
#include <ATen/core/ivalue.h>

#include <string>
#include <vector>

namespace td::engine::runtime {

// Returns the unpickled top-level object (a GenericDict for a state_dict).
c10::IValue loadTorchSavedDict(const std::vector<char>& zipBytes);

// Exposed for tests: the pickle without the top-level object's trailing `state BUILD` (unchanged when
// there is none). Throws td::engine::Error on an opcode it does not know.
std::string stripTopLevelBuild(const std::string& pickle);

}  // namespace td::engine::runtime
