// Scene -> PdmScene: direct copies of the annotations, on-route lanes and the PDM route centreline.
#include "engine/eval/from_scene.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <queue>
#include <set>
#include <unordered_map>

#include "engine/core/error.hpp"
#include "engine/eval/ego_state.hpp"

namespace td::engine::eval {

namespace {

Polygon toPolygon(const std::vector<Eigen::Vector2d>& pts) {
  return Polygon(pts.begin(), pts.end());
}

double centrelineLength(const data::Lane& lane) {
  double s = 0.0;
  for (size_t i = 1; i < lane.centerline.size(); ++i)
    s += (lane.centerline[i] - lane.centerline[i - 1]).norm();
  return s;
}

bool onRoute(const data::Lane& lane, const std::set<int>& routeSet) {
  return routeSet.count(lane.roadblock) > 0;
}

}  // namespace

namespace {

// Nearest vertex of a lane's baseline to p and the baseline heading there (nuPlan's discrete_path:
// heading to the next vertex, the last vertex repeats the one before). First minimum, as argmin.
void nearestBaselineState(const data::Lane& lane, const Vec2& p, double& dist, double& heading) {
  size_t k = 0;
  double best = 1e300;
  for (size_t j = 0; j < lane.centerline.size(); ++j) {
    const double d = (lane.centerline[j] - p).norm();
    if (d < best) best = d, k = j;
  }
  const size_t a = std::min(k, lane.centerline.size() - 2);
  const Vec2 dir = lane.centerline[a + 1] - lane.centerline[a];
  dist = best;
  heading = std::atan2(dir.y(), dir.x());
}

double normalizeAngle(double a) {  // pdm_geometry_utils.normalize_angle
  return std::atan2(std::sin(a), std::cos(a));
}

// The roadblock graph of our map format (see correctRoute in the header).
struct RoadblockGraph {
  std::vector<int> ids;  // first appearance in map.lanes
  std::unordered_map<int, size_t> index;
  std::vector<std::vector<size_t>> lanes;  // interior lanes (indices into map.lanes)
  std::vector<std::vector<int>> outgoing, incoming;
  std::vector<bool> connector;
  std::vector<std::vector<Polygon>> polygons;  // the roadblock polygon, else its lanes' polygons

  explicit RoadblockGraph(const data::MapAnnotations& map) {
    for (size_t i = 0; i < map.lanes.size(); ++i) {
      const data::Lane& l = map.lanes[i];
      auto it = index.find(l.roadblock);
      if (it == index.end()) {
        it = index.emplace(l.roadblock, ids.size()).first;
        ids.push_back(l.roadblock);
        lanes.emplace_back();
        connector.push_back(l.connector);
      }
      lanes[it->second].push_back(i);
    }
    outgoing.resize(ids.size());
    incoming.resize(ids.size());
    polygons.resize(ids.size());
    std::unordered_map<int, int> roadblockOfLane;
    for (const data::Lane& l : map.lanes) roadblockOfLane[l.id] = l.roadblock;
    for (const data::Lane& l : map.lanes) {
      for (int succ : l.successors) {
        const auto f = roadblockOfLane.find(succ);
        if (f == roadblockOfLane.end() || f->second == l.roadblock) continue;
        auto& out = outgoing[index.at(l.roadblock)];
        if (std::find(out.begin(), out.end(), f->second) == out.end()) out.push_back(f->second);
        auto& in = incoming[index.at(f->second)];
        if (std::find(in.begin(), in.end(), l.roadblock) == in.end()) in.push_back(l.roadblock);
      }
    }
    for (const data::DrivablePolygon& d : map.drivable) {
      const auto it = index.find(d.roadblock);
      if (it != index.end() && !d.intersection && polygons[it->second].empty())
        polygons[it->second].push_back(toPolygon(d.polygon));
    }
    for (size_t r = 0; r < ids.size(); ++r) {
      if (!polygons[r].empty()) continue;
      for (size_t li : lanes[r])
        if (map.lanes[li].polygon.size() >= 3)
          polygons[r].push_back(toPolygon(map.lanes[li].polygon));
    }
  }
  bool has(int id) const { return index.count(id) > 0; }
  double distance(int id, const Vec2& p) const {
    double d = 1e300;
    for (const Polygon& poly : polygons[index.at(id)])
      d = std::min(d, pointPolygonDistance(poly, p));
    return d;
  }
  double overlapArea(int a, int b) const {
    double area = 0.0;
    for (const Polygon& p : polygons[index.at(a)])
      for (const Polygon& q : polygons[index.at(b)]) area += intersectionArea(p, q);
    return area;
  }
};

// BreadthFirstSearchRoadBlock.search as NAVSIM writes it: a queue with None depth markers, no
// visited set, parent[(id, depth)] overwritten by the last edge that reaches it, the last pushed
// edge as the path end when no target is found. Returns the path (driving order when forward, from
// the found roadblock back to the start when backward) and whether a target was found.
std::pair<std::vector<int>, bool> bfsRoadblocks(const RoadblockGraph& g, int start,
                                                const std::vector<int>& targets, int maxDepth,
                                                bool forward) {
  constexpr int kMarker = std::numeric_limits<int>::min();
  std::deque<int> queue = {start, kMarker};
  std::map<std::pair<int, int>, int> parent;  // (id, depth) -> parent id (kMarker: none)
  int depth = 1, endEdge = start, endDepth = 1;
  bool found = false;
  parent[{start, 1}] = kMarker;
  while (!queue.empty()) {
    const int cur = queue.front();
    queue.pop_front();
    if (depth > maxDepth) break;
    if (cur == kMarker) {
      ++depth;
      queue.push_back(kMarker);
      if (queue.front() == kMarker) break;
      continue;
    }
    if (std::find(targets.begin(), targets.end(), cur) != targets.end()) {
      endEdge = cur;
      endDepth = depth;
      found = true;
      break;
    }
    const auto& next = forward ? g.outgoing[g.index.at(cur)] : g.incoming[g.index.at(cur)];
    for (int n : next) {
      queue.push_back(n);
      parent[{n, depth + 1}] = cur;
      endEdge = n;
      endDepth = depth + 1;
    }
  }
  std::vector<int> path = {endEdge};
  for (int e = endEdge, d = endDepth; parent.at({e, d}) != kMarker; --d) {
    e = parent.at({e, d});
    path.push_back(e);
  }
  if (forward) std::reverse(path.begin(), path.end());
  return {path, found};
}

// get_current_roadblock_candidates: the ego's roadblock and the candidate list.
int currentRoadblock(const data::MapAnnotations& map, const RoadblockGraph& g,
                     const std::set<int>& route, const Pose2& ego, std::vector<int>& candidateIds) {
  constexpr double kHeadingThreshold = kPi / 4.0, kDisplacementThreshold = 3.0, kRadius = 1.0;
  std::vector<int> candidates;
  // nuPlan returns the ROADBLOCK layer, then ROADBLOCK_CONNECTOR.
  for (bool conn : {false, true})
    for (size_t r = 0; r < g.ids.size(); ++r)
      if (g.connector[r] == conn && g.distance(g.ids[r], ego.position()) <= kRadius)
        candidates.push_back(g.ids[r]);
  if (candidates.empty()) {
    for (bool conn : {false, true}) {
      int best = 0;
      double bestDist = 1e300;
      for (size_t r = 0; r < g.ids.size(); ++r) {
        if (g.connector[r] != conn) continue;
        const double d = g.distance(g.ids[r], ego.position());
        if (d < bestDist) bestDist = d, best = g.ids[r];
      }
      if (bestDist < 1e300) candidates.push_back(best);
    }
  }
  std::vector<int> onRoute, others;
  std::vector<double> onRouteErr, otherErr, blockErr;
  for (int id : candidates) {
    double laneDisp = 1e300;
    for (size_t li : g.lanes[g.index.at(id)]) {
      const data::Lane& lane = map.lanes[li];
      if (lane.centerline.size() < 2) continue;
      double disp = 0.0, heading = 0.0;
      nearestBaselineState(lane, ego.position(), disp, heading);
      const double headingErr = std::abs(normalizeAngle(heading - ego.heading));
      laneDisp = std::min(laneDisp, disp);
      if (headingErr < kHeadingThreshold && disp < kDisplacementThreshold) {
        if (route.count(id))
          onRoute.push_back(id), onRouteErr.push_back(disp);
        else
          others.push_back(id), otherErr.push_back(disp);
      }
    }
    blockErr.push_back(laneDisp);
  }
  auto argmin = [](const std::vector<double>& v) {
    return static_cast<size_t>(std::min_element(v.begin(), v.end()) - v.begin());
  };
  if (!onRoute.empty()) {
    candidateIds = onRoute;
    return onRoute[argmin(onRouteErr)];
  }
  if (!others.empty()) {
    candidateIds = others;
    return others[argmin(otherErr)];
  }
  candidateIds = candidates;
  return candidates.empty() ? 0 : candidates[argmin(blockErr)];
}

}  // namespace

std::vector<int> correctRoute(const data::MapAnnotations& map, const std::vector<int>& route,
                              const Pose2& rearAxle) {
  const RoadblockGraph g(map);
  // _load_route_dicts: repeated ids dropped, order kept; ids the map lacks dropped.
  std::vector<int> ids;
  for (int id : route)
    if (g.has(id) && std::find(ids.begin(), ids.end(), id) == ids.end()) ids.push_back(id);
  if (ids.empty() || g.ids.empty()) return ids;
  const std::set<int> routeSet(ids.begin(), ids.end());
  std::vector<int> candidates;
  const int start = currentRoadblock(map, g, routeSet, rearAxle, candidates);

  // Fix 1: the ego starts off the route.
  if (!candidates.empty() && !routeSet.count(start)) {
    auto [path, found] = bfsRoadblocks(g, ids.front(), candidates, 15, false);
    if (found) {
      ids.insert(ids.begin(), path.begin(), path.end() - 1);
    } else {
      const std::vector<int> firstThree(ids.begin(), ids.begin() + std::min<size_t>(3, ids.size()));
      auto [fwd, ok] = bfsRoadblocks(g, start, firstThree, 30, true);
      if (ok) {
        const size_t end = std::find(ids.begin(), ids.end(), fwd.back()) - ids.begin();
        ids.erase(ids.begin(), ids.begin() + static_cast<long>(end + 1));
        ids.insert(ids.begin(), fwd.begin(), fwd.end());
      }
    }
  }
  // Fix 2: link consecutive roadblocks that are not connected.
  std::vector<std::pair<size_t, std::vector<int>>> inserts;
  for (size_t i = 0; i + 1 < ids.size(); ++i) {
    const auto& in = g.incoming[g.index.at(ids[i + 1])];
    if (std::find(in.begin(), in.end(), ids[i]) != in.end()) continue;
    auto [path, found] = bfsRoadblocks(g, ids[i], {ids[i + 1]}, 30, true);
    if (found && path.size() >= 3)
      inserts.emplace_back(i, std::vector<int>(path.begin() + 1, path.end() - 1));
  }
  size_t offset = 1;
  for (const auto& [i, path] : inserts) {
    ids.insert(ids.begin() + static_cast<long>(i + offset), path.begin(), path.end());
    offset += path.size();
  }
  // Fix 3: remove_route_loops, over roadblock connectors only.
  std::vector<int> seenConnectors;
  for (size_t idx = 0; idx < ids.size(); ++idx) {
    if (!g.connector[g.index.at(ids[idx])]) continue;
    bool loop = false;
    for (int prev : seenConnectors)
      if (g.overlapArea(prev, ids[idx]) > 1.0) loop = true;
    if (loop && !seenConnectors.empty()) {
      ids.resize(idx);
      break;
    }
    seenConnectors.push_back(ids[idx]);
  }
  // _load_route_dicts again on the corrected ids.
  std::vector<int> out;
  for (int id : ids)
    if (std::find(out.begin(), out.end(), id) == out.end()) out.push_back(id);
  return out;
}

int startingLane(const data::MapAnnotations& map, const std::vector<int>& routeRoadblocks,
                 const Pose2& rearAxle) {
  // The route lane dictionary: interior lanes of the route roadblocks, in route order.
  std::vector<size_t> routeLanes;
  for (int rb : routeRoadblocks)
    for (size_t i = 0; i < map.lanes.size(); ++i)
      if (map.lanes[i].roadblock == rb &&
          std::find(routeLanes.begin(), routeLanes.end(), i) == routeLanes.end())
        routeLanes.push_back(i);
  const Vec2 p = rearAxle.position();
  // 1. On-route lanes whose polygon holds the rear axle: smallest heading error (first minimum).
  int best = -1;
  double bestHeadingError = 1e300;
  for (size_t i : routeLanes) {
    const data::Lane& lane = map.lanes[i];
    if (lane.centerline.size() < 2 || lane.polygon.size() < 3) continue;
    if (!pointInPolygon(toPolygon(lane.polygon), p)) continue;
    double dist = 0.0, heading = 0.0;
    nearestBaselineState(lane, p, dist, heading);
    const double err = std::abs(normalizeAngle(heading - rearAxle.heading));
    if (err < bestHeadingError) bestHeadingError = err, best = static_cast<int>(i);
  }
  if (best >= 0) return best;
  // 2. The first on-route lane holding the ego's box centre, else the one nearest the footprint.
  EgoState ego;
  ego.x = rearAxle.x, ego.y = rearAxle.y, ego.heading = rearAxle.heading;
  const Vec2 centre = egoCentre(ego);
  const Polygon footprint = egoFootprint(ego);
  double closest = 1e300;
  for (size_t i : routeLanes) {
    const Polygon poly = toPolygon(map.lanes[i].polygon);
    if (poly.size() < 3) continue;
    if (pointInPolygon(poly, centre)) return static_cast<int>(i);
    const double d = polygonDistance(poly, footprint);
    if (d < closest) closest = d, best = static_cast<int>(i);
  }
  return best;
}

std::vector<int> routeLanePlan(const data::MapAnnotations& map,
                               const std::vector<int>& routeRoadblocks, const Pose2& rearAxle) {
  const int start = startingLane(map, routeRoadblocks, rearAxle);
  if (start < 0) return {};
  const std::set<int> routeSet(routeRoadblocks.begin(), routeRoadblocks.end());
  std::unordered_map<int, size_t> byId;
  for (size_t i = 0; i < map.lanes.size(); ++i) byId[map.lanes[i].id] = i;

  // Target: the last roadblock of the window of kRouteSearchDepth route roadblocks that starts at
  // the starting lane's roadblock.
  const auto it = std::find(routeRoadblocks.begin(), routeRoadblocks.end(),
                            map.lanes[static_cast<size_t>(start)].roadblock);
  const size_t startIdx = it == routeRoadblocks.end() ? 0 : it - routeRoadblocks.begin();
  const size_t endIdx = std::min(routeRoadblocks.size(), startIdx + kRouteSearchDepth) - 1;
  const int target = routeRoadblocks[endIdx];

  struct Node {
    double dist;
    int depth;
    size_t lane;
    bool operator>(const Node& o) const { return dist > o.dist; }
  };
  std::priority_queue<Node, std::vector<Node>, std::greater<Node>> frontier;
  std::map<size_t, double> bestDist;
  std::map<size_t, long> parent;
  std::set<size_t> expanded;
  std::vector<Node> expandedOrder;
  const size_t s = static_cast<size_t>(start);
  frontier.push({centrelineLength(map.lanes[s]), 0, s});
  bestDist[s] = centrelineLength(map.lanes[s]);
  parent[s] = -1;
  long end = -1;
  while (!frontier.empty()) {
    const Node n = frontier.top();
    frontier.pop();
    if (expanded.count(n.lane)) continue;
    expanded.insert(n.lane);
    expandedOrder.push_back(n);
    if (map.lanes[n.lane].roadblock == target) {
      end = static_cast<long>(n.lane);
      break;
    }
    for (int succId : map.lanes[n.lane].successors) {
      const auto f = byId.find(succId);
      if (f == byId.end()) continue;
      const size_t m = f->second;
      if (!onRoute(map.lanes[m], routeSet) || expanded.count(m)) continue;
      const double alt = n.dist + centrelineLength(map.lanes[m]);
      const auto b = bestDist.find(m);
      if (b != bestDist.end() && b->second <= alt) continue;
      bestDist[m] = alt;
      parent[m] = static_cast<long>(n.lane);
      frontier.push({alt, n.depth + 1, m});
    }
  }
  if (end < 0) {
    // No path to the target roadblock: the deepest expanded lane, the shortest among equals.
    const Node* best = &expandedOrder.front();
    for (const Node& n : expandedOrder) {
      if (n.depth > best->depth || (n.depth == best->depth && n.dist < best->dist)) best = &n;
    }
    end = static_cast<long>(best->lane);
  }
  std::vector<int> plan;
  for (long l = end; l >= 0; l = parent.at(static_cast<size_t>(l)))
    plan.push_back(map.lanes[static_cast<size_t>(l)].id);
  std::reverse(plan.begin(), plan.end());
  return plan;
}

std::vector<Vec2> routeCentreline(const data::MapAnnotations& map,
                                  const std::vector<int>& routeRoadblocks, const Pose2& rearAxle) {
  std::unordered_map<int, size_t> byId;
  for (size_t i = 0; i < map.lanes.size(); ++i) byId[map.lanes[i].id] = i;
  std::vector<Vec2> out;
  for (int id : routeLanePlan(map, routeRoadblocks, rearAxle)) {
    for (const Eigen::Vector2d& p : map.lanes[byId.at(id)].centerline) {
      if (out.empty() || (out.back() - p).norm() > 1e-9) out.push_back(p);
    }
  }
  return out;
}

std::vector<Pose2> expertPoses(const data::Scene& scene) {
  const Pose2& now = scene.current().ego.pose;
  std::vector<Pose2> poses;
  for (int k = 0; k < data::kTargetPoses; ++k)
    poses.push_back(now.relative(scene.frame(data::kHistoryFrames + k).ego.pose));
  return poses;
}

PdmScene pdmSceneFromScene(const data::Scene& scene) {
  static_assert(kNumFrames == data::kSceneFrames - data::kCurrentFrame,
                "the scorer's 11 frames are the scene's current frame and its 10 future frames");
  const data::Frame& cur = scene.current();
  PdmScene out;
  out.token = scene.token;
  out.ego.rearAxle = cur.ego.pose;
  out.ego.vx = cur.ego.vx;
  out.ego.vy = cur.ego.vy;
  out.ego.ax = cur.ego.ax;
  out.ego.ay = cur.ego.ay;

  // Tracks, in order of first appearance; frame f of the track = scene frame 3 + f.
  std::unordered_map<std::string, size_t> trackIndex;
  for (int f = 0; f < kNumFrames; ++f) {
    for (const data::AgentBox& a : scene.frame(data::kCurrentFrame + f).annotations.agents) {
      auto it = trackIndex.find(a.track);
      if (it == trackIndex.end()) {
        PdmTrack t;
        t.id = a.track;
        try {
          t.type = objectTypeFromName(data::agentTypeName(a.type));
        } catch (const Error& e) {
          throw InputError(scene.token, e.what());
        }
        it = trackIndex.emplace(a.track, out.tracks.size()).first;
        out.tracks.push_back(std::move(t));
      }
      BoxState b;
      b.x = a.pose.x;
      b.y = a.pose.y;
      b.heading = a.pose.heading;
      b.length = a.length;
      b.width = a.width;
      b.vx = a.vx;
      b.vy = a.vy;
      out.tracks[it->second].frames[static_cast<size_t>(f)] = b;
    }
  }

  const data::MapAnnotations& map = scene.log->map;
  for (const data::DrivablePolygon& d : map.drivable) {
    out.map.drivable.push_back(
        {std::to_string(d.roadblock),
         d.intersection ? DrivableType::Intersection : DrivableType::Roadblock,
         toPolygon(d.polygon)});
  }
  // NAVSIM corrects the logged route before building the route lanes and the centreline.
  const std::vector<int> route = correctRoute(map, cur.annotations.routeRoadblocks, cur.ego.pose);
  const std::set<int> routeSet(route.begin(), route.end());
  for (const data::Lane& l : map.lanes) {
    PdmLane lane;
    lane.id = std::to_string(l.id);
    lane.connector = l.connector;
    lane.polygon = toPolygon(l.polygon);
    lane.centreline = toPolygon(l.centerline);
    // The map's lane speed limit (nuPlan speed_limit_mps); 0 when the log has none, and PDM-Closed
    // then falls back to 15 m/s.
    lane.speedLimit = l.speedLimit;
    if (onRoute(l, routeSet)) out.map.routeLaneIds.push_back(lane.id);
    out.map.lanes.push_back(std::move(lane));
  }
  out.map.routeCentreline = routeCentreline(map, route, cur.ego.pose);
  for (const data::TrafficLightState& t : cur.annotations.trafficLights)
    if (t.status == data::TrafficLightStatus::kRed)
      out.redLightConnectors.push_back(std::to_string(t.laneConnector));
  return out;
}

}  // namespace td::engine::eval
