// Red traffic lights in PDM-Closed's observation, as NAVSIM v1.1 puts them there
// (pdm_observation.py _get_traffic_light_geometries, pdm_generator.py _update_leading_agents).
#pragma once
#include <optional>
#include <vector>

#include "engine/eval/geometry.hpp"
#include "engine/eval/pdm_scene.hpp"

namespace td::engine::eval {

// The polygons of the on-route lane connectors whose light is red now (NAVSIM reads the traffic
// light data of iteration 0 and keeps it for the whole horizon). NAVSIM adds them to the occupancy
// map as "red_light_<id>" objects; its scorer skips those tokens in no-collision and TTC, so they
// change only PDM-Closed's IDM leader, which is what planPdmClosed uses them for.
std::vector<Polygon> redLightPolygons(const PdmScene& scene);

// The gap (m, from the ego's front bumper along `path`) to the nearest red-light polygon that is
// ahead: its centroid projects beyond the ego's rear-axle progress (NAVSIM's "progress >
// current_ego_progress") and it starts within `lookahead` of the front bumper. 0 when the ego
// already overlaps it (PDM-Closed then brakes, as NAVSIM's does). nullopt when none is ahead.
std::optional<double> redLightGap(const Polyline& path, double rearProgress,
                                  const std::vector<Polygon>& redLights, double lookahead);

}  // namespace td::engine::eval
