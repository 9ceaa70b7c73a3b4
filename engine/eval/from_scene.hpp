// Adapter from the dataset's Scene (engine/data, evaluation annotations) to the scorer's PdmScene,
// plus the logged expert future as an 8-pose trajectory.
#pragma once
#include <string>
#include <vector>

#include "engine/core/se2.hpp"
#include "engine/data/scene.hpp"
#include "engine/eval/pdm_scene.hpp"

namespace td::engine::eval {

// Builds the scorer's input from one scene (NAVSIM metric_cache_processor.py, on our format):
// token; ego rear axle and vx, vy, ax, ay of the current frame; tracks from frames 3..13 (current +
// 10 future) grouped by track token; drivable polygons (intersection -> Intersection, else
// Roadblock); every lane and connector; on-route lanes = lanes of the route roadblocks; the route
// centreline from routeCentreline(). Throws InputError(token, ...) on an unknown object type.
PdmScene pdmSceneFromScene(const data::Scene& scene);

// PDM-Closed's starting lane (pdm_closed_planner._get_starting_lane): among the on-route lanes
// whose polygon holds the rear axle, the one whose centreline heading at the nearest vertex is
// closest to the ego heading (within kMaxStartHeadingError); else the on-route lane with the
// nearest centreline. Returns an index into map.lanes, or -1 when no lane is on the route.
constexpr double kMaxStartHeadingError = kPi / 4.0;
int startingLane(const data::MapAnnotations& map, const std::vector<int>& routeRoadblocks,
                 const Pose2& rearAxle);

// The PDM centreline (pdm_closed_planner._get_discrete_centerline): Dijkstra from the starting lane
// over successor edges restricted to on-route lanes, edge cost = centreline length, goal = a lane
// of the last route roadblock within kRouteSearchDepth roadblocks of the starting lane's; without a
// path to the goal, the deepest expanded lane (fewest metres among equals), as PDM's Dijkstra does.
// The lanes' centrelines are concatenated (consecutive duplicates dropped). Empty if no route lane.
constexpr int kRouteSearchDepth = 30;
std::vector<Vec2> routeCentreline(const data::MapAnnotations& map,
                                  const std::vector<int>& routeRoadblocks, const Pose2& rearAxle);
// The lane ids along that route plan, in driving order (for display and tests).
std::vector<int> routeLanePlan(const data::MapAnnotations& map,
                               const std::vector<int>& routeRoadblocks, const Pose2& rearAxle);

// The logged human future (NAVSIM's "expert"/human agent): frames 4..11 relative to the current
// rear axle, 8 poses at 0.5 ... 4.0 s.
std::vector<Pose2> expertPoses(const data::Scene& scene);

}  // namespace td::engine::eval
