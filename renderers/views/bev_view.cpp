// The BEV view: draws a BevView into a rectangle of an ImDrawList.
#include "renderers/views/bev_view.hpp"

#include <algorithm>
#include <cmath>

#include "engine/core/error.hpp"

namespace td::render {

SampleColoring parseSampleColoring(const std::string& name) {
  if (name == "sample") return SampleColoring::kSample;
  if (name == "step") return SampleColoring::kStep;
  if (name == "score") return SampleColoring::kScore;
  throw td::engine::UsageError("unknown sample colouring '" + name + "' (sample, step, score)");
}

BevTransform bevTransform(const Rect& r, float centreX, float centreY, float spanMetres) {
  BevTransform t;
  t.centrePx = r.centre();
  t.centreX = centreX;
  t.centreY = centreY;
  t.pixelsPerMetre = std::min(r.w, r.h) / std::max(spanMetres, 1e-3f);
  return t;
}

void drawLidarUnderlay(ImDrawList& dl, const BevTransform& t, int bins, float range,
                       const std::vector<float>& data, ImU32 color) {
  if (bins <= 0 || data.size() != size_t(bins) * bins) return;
  const float cell = 2.0f * range / bins;
  for (int i = 0; i < bins; ++i)
    for (int j = 0; j < bins; ++j) {
      const float v = data[size_t(i) * bins + j];
      if (!(v > 0)) continue;  // most bins are empty: skip them
      // Bin (i, j) covers x in [-R + i c, -R + (i+1) c), y in [-R + j c, -R + (j+1) c).
      const ImVec2 a = t.toPixel(-range + (i + 1) * cell, -range + (j + 1) * cell);
      const ImVec2 b = t.toPixel(-range + i * cell, -range + j * cell);
      dl.AddRectFilled(a, b, withAlpha(color, unsigned(std::clamp(v, 0.0f, 1.0f) * 255)));
    }
}

void drawTrajectory(ImDrawList& dl, const BevTransform& t, const Trajectory& traj, ImU32 color,
                    float width, bool fromOrigin, bool waypoints, bool dashed) {
  std::vector<ImVec2> pts;
  if (fromOrigin) pts.push_back(t.toPixel(0, 0));
  for (int i = 0; i < traj.size(); ++i)
    pts.push_back(t.toPixel(traj.poses[3 * i], traj.poses[3 * i + 1]));
  if (pts.size() >= 2) {
    if (dashed)
      drawDashedPolyline(dl, pts, color, width);
    else
      dl.AddPolyline(pts.data(), int(pts.size()), color, 0, width);
  }
  if (waypoints)
    for (size_t i = fromOrigin ? 1 : 0; i < pts.size(); ++i)
      dl.AddCircleFilled(pts[i], width + 1.5f, color, 12);
}

namespace {
void drawBox(ImDrawList& dl, const BevTransform& t, float x, float y, float heading, float front,
             float back, float halfW, ImU32 color, float width, bool filled) {
  const float c = std::cos(heading), s = std::sin(heading);
  const float lx[4] = {front, front, -back, -back}, ly[4] = {halfW, -halfW, -halfW, halfW};
  ImVec2 p[4];
  for (int i = 0; i < 4; ++i)
    p[i] = t.toPixel(x + c * lx[i] - s * ly[i], y + s * lx[i] + c * ly[i]);
  if (filled) dl.AddConvexPolyFilled(p, 4, withAlpha(color, 70));
  dl.AddPolyline(p, 4, color, ImDrawFlags_Closed, width);
}
}  // namespace

void drawEgoBox(ImDrawList& dl, const BevTransform& t, const Style& s) {
  // The origin is the rear axle: a 4.9 m x 1.9 m car with a 1.0 m rear overhang.
  drawBox(dl, t, 0, 0, 0, 3.9f, 1.0f, 0.95f, s.ego, 1.5f, true);
  dl.AddTriangleFilled(t.toPixel(3.9f, 0), t.toPixel(3.0f, 0.5f), t.toPixel(3.0f, -0.5f), s.ego);
}

namespace {
// The BEV's content (map, LiDAR, trajectories, ego) and its labels (colour bar, legend, scale bar,
// title); the legend is collected in either case. `content` and `labels` pick what is drawn.
void drawBevParts(ImDrawList& dl, const Rect& r, const BevView& v, const Style& s, bool content,
                  bool labels) {
  dl.PushClipRect(r.min(), r.max(), true);
  const BevTransform t = bevTransform(r, v.centreX, v.centreY, v.spanMetres);
  std::vector<LegendEntry> legend;
  if (content) {
    dl.AddRectFilled(r.min(), r.max(), s.background);

    // Range rings every 10 m give a sense of distance without cluttering the samples.
    for (int m = 10; m <= 60; m += 10)
      dl.AddCircle(t.toPixel(0, 0), m * t.pixelsPerMetre, s.grid, 96, 1.0f);
    drawLidarUnderlay(dl, t, v.lidarBins, v.lidarRange, v.lidar, IM_COL32(200, 205, 215, 255));
  }

  if (v.annotations.show) {
    if (content) {
      for (const auto& poly : v.annotations.drivable) {
        std::vector<ImVec2> p;
        for (const auto& q : poly) p.push_back(t.toPixel(q.x, q.y));
        if (p.size() >= 3)
          dl.AddPolyline(p.data(), int(p.size()), withAlpha(s.annotation, 120), ImDrawFlags_Closed,
                         1.0f);
      }
      for (const auto& lane : v.annotations.lanes) {
        std::vector<ImVec2> p;
        for (const auto& q : lane) p.push_back(t.toPixel(q.x, q.y));
        drawDashedPolyline(dl, p, withAlpha(s.annotation, 150), 1.0f, 5.0f, 5.0f);
      }
      for (const auto& a : v.annotations.agents)
        drawBox(dl, t, a.x, a.y, a.heading, 0.5f * a.length, 0.5f * a.length, 0.5f * a.width,
                s.annotation, 1.5f, true);
    }
    legend.push_back({s.annotation, "annotations (eval only)", true});
  }

  if (v.target.size() > 0) {
    if (content)
      drawTrajectory(dl, t, v.target, s.target, s.lineWidth + 1.0f, true, v.showWaypoints);
    legend.push_back({s.target, "target"});
  }

  if (!v.layers.empty()) {
    const SampleLayer& last = v.layers.back();
    if (v.coloring == SampleColoring::kStep) {
      for (const auto& layer : v.layers) {
        if (!content) break;
        const double frac = v.numSteps > 0 ? double(layer.step) / v.numSteps : 1.0;
        for (const auto& tr : layer.samples)
          drawTrajectory(dl, t, tr, colormapU32(s.sequential, frac, 200), s.sampleLineWidth, true,
                         false);
      }
      legend.push_back({colormapU32(s.sequential, 1.0), "samples by step (colour bar)"});
    } else {
      for (size_t k = 0; content && k < last.samples.size(); ++k) {
        ImU32 c = categoricalColor(int(k), 210);
        if (v.coloring == SampleColoring::kScore && k < v.scores.size()) {
          const float span = std::max(v.scoreMax - v.scoreMin, 1e-6f);
          c = colormapU32(s.sequential, std::clamp((v.scores[k] - v.scoreMin) / span, 0.0f, 1.0f),
                          220);
        }
        drawTrajectory(dl, t, last.samples[k], c, s.sampleLineWidth, true, v.showWaypoints);
      }
      const bool byScore = v.coloring == SampleColoring::kScore && !v.scores.empty();
      legend.push_back({byScore ? colormapU32(s.sequential, 1.0) : categoricalColor(0),
                        std::to_string(last.samples.size()) + " samples, step " +
                            std::to_string(last.step) + "/" + std::to_string(v.numSteps) +
                            (byScore ? " (colour bar)" : "")});
    }
    if (v.chosen >= 0 && v.chosen < int(last.samples.size())) {
      if (content)
        drawTrajectory(dl, t, last.samples[size_t(v.chosen)], s.chosen, s.lineWidth + 1.0f, true,
                       v.showWaypoints);
      legend.push_back({s.chosen, "chosen plan"});
    }
  }
  if (content) drawEgoBox(dl, t, s);
  if (!labels) {
    dl.PopClipRect();
    return;
  }

  // The bar sits at the right edge, far enough in that its title (drawn left-aligned above it,
  // e.g. "PDMS (eval only)") stays inside the view.
  auto placeBar = [&](const ColorBar& bar) {
    const float w = std::max(colorBarWidth(s, bar), textSize(s, bar.label).x + 2.0f);
    drawColorBar(dl, s, Rect{r.x + r.w - w - 6, r.y + r.h * 0.45f, w, r.h * 0.4f}, bar);
  };
  if (v.coloring == SampleColoring::kStep && !v.layers.empty())
    placeBar(ColorBar{s.sequential, 0.0, double(v.numSteps), "step"});
  else if (v.coloring == SampleColoring::kScore && !v.scores.empty())
    placeBar(ColorBar{s.sequential, v.scoreMin, v.scoreMax, v.scoreLabel});
  if (v.showLegend) drawLegend(dl, s, r, legend);
  if (v.showScaleBar) drawScaleBar(dl, s, r, t.pixelsPerMetre);
  if (!v.title.empty()) drawTitle(dl, s, r, v.title);
  dl.PopClipRect();
}
}  // namespace

void drawBev(ImDrawList& dl, const Rect& r, const BevView& v, const Style& s) {
  drawBevParts(dl, r, v, s, true, true);
}
void drawBevContent(ImDrawList& dl, const Rect& r, const BevView& v, const Style& s) {
  drawBevParts(dl, r, v, s, true, false);
}
void drawBevLabels(ImDrawList& dl, const Rect& r, const BevView& v, const Style& s) {
  drawBevParts(dl, r, v, s, false, true);
}

}  // namespace td::render
