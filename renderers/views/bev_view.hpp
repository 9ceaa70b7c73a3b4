// Bird's-eye view: LiDAR histogram underlay, eval-only annotations, target trajectory, K samples at
// a denoising step (coloured by sample, step or score), the chosen plan, ego box, scale bar,
// zoom/pan.
#pragma once
#include <string>
#include <vector>

#include "renderers/views/view_common.hpp"

namespace td::render {

// Poses in the ego frame (x forward, y left, metres; heading in radians), flat [T][3].
struct Trajectory {
  std::vector<float> poses;
  int size() const { return int(poses.size() / 3); }
};

struct AgentBox2 {  // an annotated box in the ego frame
  float x = 0, y = 0, heading = 0, length = 4.5f, width = 1.9f;
};

// Evaluation-only map and agents (never model inputs); drawn only when `show` and labelled so.
struct BevAnnotations {
  bool show = false;
  std::vector<std::vector<ImVec2>> lanes;     // centrelines, ego frame metres (x, y)
  std::vector<std::vector<ImVec2>> drivable;  // polygons, ego frame metres
  std::vector<AgentBox2> agents;
};

enum class SampleColoring { kSample, kStep, kScore };
SampleColoring parseSampleColoring(const std::string& name);  // sample | step | score (UsageError)

// One denoising step's K samples.
struct SampleLayer {
  int step = 0;  // index into the trace (0 = pure noise)
  std::vector<Trajectory> samples;
};

struct BevView {
  // Camera: the ego-frame point drawn at the rect centre and the metres spanned by the rect's
  // shorter side (zoom). Forward (x) points up, left (y) points left.
  float centreX = 12.0f, centreY = 0.0f, spanMetres = 64.0f;
  // LiDAR histogram [x-bin][y-bin] in [0, 1] over [-range, range]^2 (the model's input grid).
  int lidarBins = 0;
  float lidarRange = 32.0f;
  std::vector<float> lidar;
  BevAnnotations annotations;
  Trajectory target;
  // Layers in ascending step; kSample and kScore draw the last one, kStep draws all of them
  // coloured by step / numSteps.
  std::vector<SampleLayer> layers;
  int numSteps = 1;
  SampleColoring coloring = SampleColoring::kSample;
  std::vector<float> scores;         // per sample of the last layer (kScore); higher is better
  float scoreMin = 0, scoreMax = 1;  // colour-bar range; scores outside it are clamped
  std::string scoreLabel = "PDMS (eval only)";  // the colour bar's title
  int chosen = -1;                              // index into the last layer's samples; -1: none
  bool showLegend = true, showScaleBar = true, showWaypoints = true;
  std::string title;
};

// The ego-frame to pixel mapping of a BEV drawn in `r`.
struct BevTransform {
  ImVec2 centrePx;
  float centreX = 0, centreY = 0;
  float pixelsPerMetre = 1;
  ImVec2 toPixel(float x, float y) const {
    return {centrePx.x - (y - centreY) * pixelsPerMetre,
            centrePx.y - (x - centreX) * pixelsPerMetre};
  }
};
BevTransform bevTransform(const Rect& r, float centreX, float centreY, float spanMetres);

void drawBev(ImDrawList& dl, const Rect& r, const BevView& view, const Style& style);
// drawBev in two passes, for views that draw overlays (x̂₀, a highlighted sample) between them:
// the content (background, map, LiDAR, trajectories, ego), then the labels (colour bar, legend,
// scale bar, title), so no overlay ever covers a label. Content then labels == drawBev.
void drawBevContent(ImDrawList& dl, const Rect& r, const BevView& view, const Style& style);
void drawBevLabels(ImDrawList& dl, const Rect& r, const BevView& view, const Style& style);

// Pieces reused by the attention view and the filmstrip.
void drawLidarUnderlay(ImDrawList& dl, const BevTransform& t, int bins, float range,
                       const std::vector<float>& data, ImU32 color);
void drawTrajectory(ImDrawList& dl, const BevTransform& t, const Trajectory& traj, ImU32 color,
                    float width, bool fromOrigin, bool waypoints, bool dashed = false);
void drawEgoBox(ImDrawList& dl, const BevTransform& t, const Style& s);

}  // namespace td::render
