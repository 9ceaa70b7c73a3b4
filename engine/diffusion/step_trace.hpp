// The per-step record of a sampling run (torch-free, so panels and renderers can read it).
#pragma once
#include <cstddef>
#include <vector>

namespace td::engine::diffusion {

// Arrays are row-major float32 in metres/radians, ego frame: xt is [steps + 1][K][T_f][3] (entry 0 is
// the start, entry s+1 the state after step s); x0 is [steps][K][T_f][3] (the prediction at step s).
struct StepTrace {
  int numSteps = 0, numSamples = 0, numPoses = 0;
  std::vector<int> timesteps;  // diffusion t used at each step
  std::vector<float> xt, x0;
  const float* xtAt(int step, int sample) const {
    return xt.data() + (size_t(step) * numSamples + sample) * numPoses * 3;
  }
  const float* x0At(int step, int sample) const {
    return x0.data() + (size_t(step) * numSamples + sample) * numPoses * 3;
  }
};

}  // namespace td::engine::diffusion
