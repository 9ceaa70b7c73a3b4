// Camera view: the stitched front cameras (L0 | F0 | R0) as a texture, with ego-frame trajectories
// projected through each camera's calibration, clipped at the near plane and the image border, and
// faded with depth.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "engine/data/scene.hpp"
#include "renderers/views/bev_view.hpp"

namespace td::render {

// Where one stored camera image sits inside the stitched image (engine/data/features.hpp
// stitchCameras: Transfuser crop where the layout is "raw", hconcat L0|F0|R0, then a resize).
struct StitchedCamera {
  td::engine::data::CameraCalibration calib;
  double cropX = 0, cropY = 0;   // pixels removed on the left / top of the stored image
  double x0 = 0;                 // first column of this camera in the hconcat image (before resize)
  double width = 0, height = 0;  // size after the crop
};
struct StitchLayout {
  std::vector<StitchedCamera> cameras;
  double totalWidth = 0, height = 0;  // hconcat size before the resize
};
StitchLayout stitchLayout(
    const std::array<td::engine::data::CameraCalibration, td::engine::data::kNumCameras>& cams);

// A projected, clipped 2D segment in stitched-image pixel units (before the resize; multiply by
// displayed/totalWidth), with the camera-frame depth of both ends.
struct ProjectedSegment {
  ImVec2 a, b;
  float depthA = 0, depthB = 0;
};
// Projects the polyline of ego-frame points (x, y, z) through camera `cam`: each segment is clipped
// at z = nearPlane in the camera frame (a point behind the camera is never drawn), then at the
// camera's own image border. Straight 3D segments stay straight under a pinhole, so no resampling.
std::vector<ProjectedSegment> projectPolyline(const StitchedCamera& cam,
                                              const std::vector<Eigen::Vector3d>& pts,
                                              double nearPlane = 0.5);

struct CameraTrajectory {
  Trajectory traj;  // ego frame; drawn on the ground (z = groundZ), starting at the ego origin
  ImU32 color = 0;
  float width = 2.0f;
  std::string label;  // legend entry ("" for none)
};

struct CameraView {
  ImTextureID texture = nullptr;  // the stitched RGB image (its size is imageWidth x imageHeight)
  int imageWidth = 0, imageHeight = 0;
  StitchLayout layout;
  std::vector<CameraTrajectory> trajectories;  // drawn in order: samples, then target, chosen last
  float groundZ = 0.0f;  // ego-frame height of the trajectory (the rear axle sits on the ground)
  float fadeDistance = 60.0f;  // depth at which a line has faded to its minimum opacity
  bool showLegend = true;
  std::string title;
};

// The part of `r` the image occupies (aspect kept, centred).
Rect fitImage(const Rect& r, int imageWidth, int imageHeight);
void drawCameras(ImDrawList& dl, const Rect& r, const CameraView& view, const Style& style);

}  // namespace td::render
