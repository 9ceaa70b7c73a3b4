// Red-light lane connectors as static obstacles for PDM-Closed's IDM (NAVSIM v1.1).
#include "engine/eval/traffic_lights.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "engine/eval/ego_state.hpp"

namespace td::engine::eval {

std::vector<Polygon> redLightPolygons(const PdmScene& scene) {
  // route_lane_dict: only connectors on the route count.
  const std::set<std::string> red(scene.redLightConnectors.begin(), scene.redLightConnectors.end());
  const std::set<std::string> route(scene.map.routeLaneIds.begin(), scene.map.routeLaneIds.end());
  std::vector<Polygon> out;
  for (const PdmLane& l : scene.map.lanes)
    if (l.connector && red.count(l.id) && route.count(l.id) && l.polygon.size() >= 3)
      out.push_back(l.polygon);
  return out;
}

std::optional<double> redLightGap(const Polyline& path, double rearProgress,
                                  const std::vector<Polygon>& redLights, double lookahead) {
  std::optional<double> best;
  const double front = rearProgress + kEgoRearAxleToCentre + kEgoHalfLength;
  const double halfWidth = 0.5 * kEgoWidth;
  for (const Polygon& poly : redLights) {
    Vec2 centroid = Vec2::Zero();
    for (const Vec2& p : poly) centroid += p;
    centroid /= static_cast<double>(poly.size());
    if (path.project(centroid) <= rearProgress) continue;  // behind: NAVSIM drops it
    // Nearest part of the polygon that meets the ego's corridor along the path.
    double sMin = 1e300;
    for (const Vec2& c : poly) {
      const double s = path.project(c);
      const Pose2 on = path.interpolate(s);
      const Vec2 d = c - on.position();
      const double lat = -std::sin(on.heading) * d.x() + std::cos(on.heading) * d.y();
      if (std::abs(lat) > halfWidth + 2.0) continue;  // a vertex far to the side of the path
      sMin = std::min(sMin, s);
    }
    if (sMin > front + lookahead) continue;
    const double gap = std::max(0.0, sMin - front);
    if (!best || gap < *best) best = gap;
  }
  return best;
}

}  // namespace td::engine::eval
