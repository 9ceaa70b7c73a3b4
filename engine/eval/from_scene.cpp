// Scene -> PdmScene: direct copies of the annotations, on-route lanes and the PDM route centreline.
#include "engine/eval/from_scene.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <queue>
#include <set>
#include <unordered_map>

#include "engine/core/error.hpp"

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

int startingLane(const data::MapAnnotations& map, const std::vector<int>& routeRoadblocks,
                 const Pose2& rearAxle) {
  const std::set<int> routeSet(routeRoadblocks.begin(), routeRoadblocks.end());
  const Vec2 p = rearAxle.position();
  int best = -1;
  double bestHeadingError = 1e300;
  for (size_t i = 0; i < map.lanes.size(); ++i) {
    const data::Lane& lane = map.lanes[i];
    if (!onRoute(lane, routeSet) || lane.centerline.size() < 2 || lane.polygon.size() < 3) continue;
    if (!pointInPolygon(toPolygon(lane.polygon), p)) continue;
    // Heading of the centreline at its vertex nearest to the rear axle (PDM reads the discrete
    // path's nearest state).
    size_t k = 0;
    double dk = 1e300;
    for (size_t j = 0; j < lane.centerline.size(); ++j) {
      const double d = (lane.centerline[j] - p).squaredNorm();
      if (d < dk) dk = d, k = j;
    }
    const size_t a = std::min(k, lane.centerline.size() - 2);
    const Vec2 dir = lane.centerline[a + 1] - lane.centerline[a];
    const double err = std::abs(wrapAngle(std::atan2(dir.y(), dir.x()) - rearAxle.heading));
    if (err < kMaxStartHeadingError && err < bestHeadingError) {
      bestHeadingError = err;
      best = static_cast<int>(i);
    }
  }
  if (best >= 0) return best;
  // No on-route lane holds the ego with a compatible heading: nearest on-route centreline.
  double bestDist = 1e300;
  for (size_t i = 0; i < map.lanes.size(); ++i) {
    const data::Lane& lane = map.lanes[i];
    if (!onRoute(lane, routeSet) || lane.centerline.size() < 2) continue;
    const Polyline c(std::vector<Vec2>(lane.centerline.begin(), lane.centerline.end()));
    if (!c.valid()) continue;
    const double d = (c.interpolate(c.project(p)).position() - p).norm();
    if (d < bestDist) bestDist = d, best = static_cast<int>(i);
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
  const std::vector<int>& route = cur.annotations.routeRoadblocks;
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
  return out;
}

}  // namespace td::engine::eval
