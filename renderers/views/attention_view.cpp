// The attention view: captured attention over BEV cells as a translucent magma overlay.
#include "renderers/views/attention_view.hpp"

#include <algorithm>
#include <cmath>

#include "engine/core/error.hpp"

namespace td::render {

using td::engine::Error;
using td::engine::runtime::AttentionMap;

std::vector<float> attentionRow(const AttentionMap& m, int head, int query) {
  if (query < 0 || query >= m.queries)
    throw Error("attention " + m.module + ": query " + std::to_string(query) +
                " out of range [0, " + std::to_string(m.queries) + ")");
  if (head < -1 || head >= m.heads)
    throw Error("attention " + m.module + ": head " + std::to_string(head) +
                " out of range (-1 = mean, 0.." + std::to_string(m.heads - 1) + ")");
  std::vector<float> row(size_t(m.keys), 0.0f);
  for (int h = 0; h < m.heads; ++h) {
    if (head >= 0 && h != head) continue;
    const float* w = m.weights.data() + (size_t(h) * m.queries + query) * m.keys;
    for (int k = 0; k < m.keys; ++k) row[size_t(k)] += w[k];
  }
  if (head < 0)
    for (auto& x : row) x /= float(m.heads);
  return row;
}

const AttentionMap* findAttention(const std::vector<AttentionMap>& maps, const std::string& module,
                                  int layer, int step) {
  const AttentionMap* best = nullptr;
  for (const auto& m : maps) {
    if (m.module != module || m.layer != layer) continue;
    if (step >= 0 ? m.step == step : (!best || m.step > best->step)) best = &m;
  }
  return best;
}

std::vector<float> attentionRollout(const AttentionMap& dit, const AttentionMap& qf, int query) {
  if (dit.keys != qf.queries)
    throw Error("attention rollout: " + dit.module + " has " + std::to_string(dit.keys) +
                " keys but " + qf.module + " has " + std::to_string(qf.queries) + " queries");
  const auto a = attentionRow(dit, -1, query);
  std::vector<float> out(size_t(qf.keys), 0.0f);
  for (int m = 0; m < qf.queries; ++m) {
    const auto b = attentionRow(qf, -1, m);
    for (int n = 0; n < qf.keys; ++n) out[size_t(n)] += a[size_t(m)] * b[size_t(n)];
  }
  return out;
}

void drawAttention(ImDrawList& dl, const Rect& r, const AttentionView& v, const Style& s) {
  BevView bev = v.bev;
  bev.showLegend = false;
  drawBev(dl, r, bev, s);
  dl.PushClipRect(r.min(), r.max(), true);
  const BevTransform t = bevTransform(r, bev.centreX, bev.centreY, bev.spanMetres);
  float wmax = 0;
  for (float w : v.weights) wmax = std::max(wmax, w);
  if (v.gridSide > 0 && v.weights.size() == size_t(v.gridSide) * v.gridSide && wmax > 0) {
    const float cell = 2.0f * v.gridRange / v.gridSide;
    for (int i = 0; i < v.gridSide; ++i)
      for (int j = 0; j < v.gridSide; ++j) {
        const float w = v.weights[size_t(i) * v.gridSide + j] / wmax;
        const ImVec2 a = t.toPixel(-v.gridRange + (i + 1) * cell, -v.gridRange + (j + 1) * cell);
        const ImVec2 b = t.toPixel(-v.gridRange + i * cell, -v.gridRange + j * cell);
        // Opacity grows with weight so the LiDAR stays readable under weak attention.
        dl.AddRectFilled(a, b, colormapU32(Colormap::kMagma, w, unsigned(40 + 170 * w)));
      }
  }
  // The map's label on its own row under the title; the colour bar (and its title) below that, so
  // neither runs into the other in a narrow view.
  const float line = textSize(s, "Ag").y;
  if (!v.label.empty()) {
    const std::string label = fitText(s, v.label, r.w - 12);
    const ImVec2 sz = textSize(s, label);
    dl.AddRectFilled({r.x + 4, r.y + line + 8}, {r.x + 8 + sz.x, r.y + 2 * line + 10},
                     withAlpha(s.background, 200));
    drawText(dl, s, {r.x + 6, r.y + line + 9}, s.dimText, label);
  }
  ColorBar bar{Colormap::kMagma, 0.0, double(wmax), "weight"};
  const float w = colorBarWidth(s, bar);
  const float top = r.y + 3 * line + 20;
  drawColorBar(dl, s, Rect{r.x + r.w - w - 6, top, w, std::max(20.0f, std::min(r.h * 0.4f, r.y + r.h - top - 30))}, bar);
  dl.PopClipRect();
}

}  // namespace td::render
