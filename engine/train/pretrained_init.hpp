// `trajdiff train --init FILE`: ImageNet weights for the image encoder from a torchvision / timm ResNet
// state_dict saved with torch.save (its own key names: conv1.weight, bn1.*, layer1.0.conv1.weight, ...).
#pragma once
#include <string>
#include <vector>

namespace td::engine::model {
class ResNetImpl;
}

namespace td::engine::train {

// What --init matched. Names are the file's (after dropping a "module." prefix that every key has).
struct InitReport {
  std::string file;
  std::vector<std::string> matched;     // copied into the encoder
  std::vector<std::string> missing;     // the encoder's tensors the file lacks: kept as initialised
  std::vector<std::string> unexpected;  // the file's tensors the encoder lacks (fc.*): ignored
  size_t encoderTensors = 0;            // parameters + buffers of the encoder
};

// Copies every tensor of FILE whose name is one of the image encoder's parameters or buffers into it
// (converted to the encoder's dtype). Throws InputError naming FILE when it cannot be read, is not a
// dict of tensors, a matched tensor's shape differs from the encoder's (both shapes in the message:
// the config's backbone is then not the file's architecture) or nothing matches at all.
InitReport loadImageEncoderInit(const std::string& file, model::ResNetImpl& encoder);

// One line per list for logs ("matched 110 of 110 tensors; missing: -; unexpected: fc.weight, fc.bias").
std::string describe(const InitReport& r);

}  // namespace td::engine::train
