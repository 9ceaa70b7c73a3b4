// The three sensor presets the model configs refer to by name.
#include "engine/data/sensor_preset.hpp"

#include "engine/core/error.hpp"

namespace td::engine::data {

SensorPreset sensorPreset(const std::string& name) {
  SensorPreset p;
  p.name = name;
  if (name == "paper") {
    p.cameraWidth = 1024, p.cameraHeight = 256, p.lidarBins = 256;
    p.lidarBeams = 32, p.lidarAzimuthSteps = 1024;
  } else if (name == "small") {
    p.cameraWidth = 512, p.cameraHeight = 128, p.lidarBins = 128;
    p.lidarBeams = 32, p.lidarAzimuthSteps = 512;
  } else if (name == "tiny") {
    p.cameraWidth = 128, p.cameraHeight = 32, p.lidarBins = 64;
    p.lidarBeams = 16, p.lidarAzimuthSteps = 256;
  } else {
    throw UsageError("unknown sensor preset '" + name + "' (expected paper, small or tiny)");
  }
  return p;
}

}  // namespace td::engine::data
