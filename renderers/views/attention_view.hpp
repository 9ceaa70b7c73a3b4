// Attention view: one captured attention map (module, layer, step, head or head-mean, query) whose
// keys are BEV cells, overlaid on the BEV; and the rollout of waypoint tokens through the Q-former
// to BEV cells.
#pragma once
#include <string>
#include <vector>

#include "engine/runtime/planner.hpp"
#include "renderers/views/bev_view.hpp"

namespace td::render {

// The key weights of `query` in `map`, for `head` (-1: mean over heads). Throws Error on a bad
// index.
std::vector<float> attentionRow(const td::engine::runtime::AttentionMap& map, int head, int query);
// The map among `maps` matching module, layer and step (step -1: the last captured step); nullptr
// if none.
const td::engine::runtime::AttentionMap* findAttention(
    const std::vector<td::engine::runtime::AttentionMap>& maps, const std::string& module,
    int layer, int step);
// Rollout (Abnar & Zuidema 2020, head-mean): waypoint-to-memory weights of `dit` [Q x M] times the
// Q-former's memory-to-BEV weights `qformer` [M x N]: row `query` of the product, length N.
std::vector<float> attentionRollout(const td::engine::runtime::AttentionMap& dit,
                                    const td::engine::runtime::AttentionMap& qformer, int query);

struct AttentionView {
  BevView bev;       // underlay (LiDAR, trajectories); its layers/legend are drawn as usual
  int gridSide = 0;  // keys = gridSide^2 BEV cells, [x-cell][y-cell] over [-range, range]^2
  float gridRange = 32.0f;
  std::vector<float> weights;  // gridSide^2
  std::string label;           // "dit.cross L1 step 19 head mean query 3"
};

void drawAttention(ImDrawList& dl, const Rect& r, const AttentionView& view, const Style& style);

}  // namespace td::render
