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
// Roadblock); every lane and connector; the route corrected by correctRoute(); on-route lanes =
// lanes of the corrected route roadblocks; the route centreline from routeCentreline(). Throws
// InputError(token, ...) on an unknown object type.
PdmScene pdmSceneFromScene(const data::Scene& scene);

// NAVSIM's route_roadblock_correction (utils/route_utils.py), run by PDMClosedPlanner before it
// builds the route lanes and the centreline. The roadblock graph comes from the lane graph
// (roadblock A -> B when a lane of A has a successor in B; a roadblock whose lanes are connectors
// is a roadblock connector) and a roadblock's polygon is its non-intersection drivable polygon,
// else its lanes' polygons. Steps: repeated ids dropped, ids not in the map dropped (NAVSIM would
// fail on them); the ego's roadblock from get_current_roadblock_candidates (roadblocks within 1 m,
// else the nearest roadblock and connector; a lane within 3 m and pi/4 of the ego makes its
// roadblock a candidate, on-route candidates first); Fix 1, an off-route start: backward BFS from
// the first route roadblock to the candidates (depth 15) prepends the path, else forward BFS from
// the ego's roadblock to one of the first 3 route roadblocks (depth 30) replaces the route up to
// it; Fix 2, every pair of consecutive roadblocks that are not linked gets the intermediate
// roadblocks of a forward BFS (depth 30) inserted; Fix 3, the route is cut at the first roadblock
// connector that overlaps an earlier one by more than 1 m^2 (a loop). BreadthFirstSearchRoadBlock's
// quirks are kept (no visited set, the last parent per depth wins).
std::vector<int> correctRoute(const data::MapAnnotations& map, const std::vector<int>& route,
                              const Pose2& rearAxle);

// PDM-Closed's starting lane (abstract_pdm_planner._get_starting_lane): among the on-route lanes
// whose polygon holds the rear axle, the one whose baseline heading at the nearest vertex is
// closest to the ego heading (first minimum); else the first on-route lane (route order) holding
// the ego's box centre, else the on-route lane whose polygon is nearest to the ego footprint.
// Returns an index into map.lanes, or -1 when no lane is on the route.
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
