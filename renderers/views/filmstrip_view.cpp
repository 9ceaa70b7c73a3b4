// The denoising filmstrip: one mini BEV per shown step, in one row (or a grid when narrow).
#include "renderers/views/filmstrip_view.hpp"

#include <algorithm>
#include <cmath>

namespace td::render {

std::vector<int> filmstripSteps(const FilmstripView& v) {
  if (!v.steps.empty()) return v.steps;
  const int entries = v.trace.numSteps + 1;
  const int n = std::clamp(v.maxFrames, 1, std::max(entries, 1));
  std::vector<int> out;
  for (int i = 0; i < n; ++i) {
    const int e = n == 1 ? entries - 1 : int(std::lround(double(i) * (entries - 1) / (n - 1)));
    if (out.empty() || out.back() != e) out.push_back(e);
  }
  return out;
}

SampleLayer traceLayer(const td::engine::diffusion::StepTrace& tr, int entry) {
  SampleLayer L;
  L.step = entry;
  if (entry < 0 || entry > tr.numSteps || tr.xt.empty()) return L;
  for (int k = 0; k < tr.numSamples; ++k) {
    const float* p = tr.xtAt(entry, k);
    L.samples.push_back(Trajectory{std::vector<float>(p, p + size_t(tr.numPoses) * 3)});
  }
  return L;
}

void drawFilmstrip(ImDrawList& dl, const Rect& r, const FilmstripView& v, const Style& s) {
  dl.PushClipRect(r.min(), r.max(), true);
  dl.AddRectFilled(r.min(), r.max(), s.background);
  const auto steps = filmstripSteps(v);
  const float head = textSize(s, "Ag").y + 10;
  Rect body{r.x, r.y + head, r.w, r.h - head};
  const int n = int(steps.size());
  // As many columns as keep the frames closest to square.
  int cols = n, rows = 1;
  for (int c = 1; c <= n; ++c) {
    const int rr = (n + c - 1) / c;
    const float a = (body.w / c) / (body.h / rr), best = (body.w / cols) / (body.h / rows);
    if (std::fabs(std::log(a)) < std::fabs(std::log(best))) cols = c, rows = rr;
  }
  const float fw = body.w / cols, fh = body.h / rows;
  for (int f = 0; f < n; ++f) {
    Rect cell{body.x + (f % cols) * fw, body.y + (f / cols) * fh, fw, fh};
    cell = cell.inset(3);
    BevView b;
    b.centreX = v.centreX;
    b.centreY = v.centreY;
    b.spanMetres = v.spanMetres;
    b.target = v.target;
    b.layers.push_back(traceLayer(v.trace, steps[size_t(f)]));
    b.numSteps = v.trace.numSteps;
    b.chosen = steps[size_t(f)] == v.trace.numSteps ? v.chosen : -1;
    b.showLegend = false;
    b.showScaleBar = f == 0;
    b.showWaypoints = false;
    const int e = steps[size_t(f)];
    std::string label = "step " + std::to_string(e) + "/" + std::to_string(v.trace.numSteps);
    if (e > 0 && e <= int(v.trace.timesteps.size()))
      label += "  t=" + std::to_string(v.trace.timesteps[size_t(e - 1)]);
    b.title = label;
    drawBev(dl, cell, b, s);
    if (v.showX0 && e < v.trace.numSteps &&
        v.trace.x0.size() >= size_t(v.trace.numSteps) * v.trace.numSamples * v.trace.numPoses * 3) {
      const auto t = bevTransform(cell, v.centreX, v.centreY, v.spanMetres);
      dl.PushClipRect(cell.min(), cell.max(), true);
      for (int k = 0; k < v.trace.numSamples; ++k) {
        const float* p = v.trace.x0At(e, k);
        const Trajectory x0{std::vector<float>(p, p + size_t(v.trace.numPoses) * 3)};
        drawTrajectory(dl, t, x0, categoricalColor(k, 230), 1.0f, true, false, true);
      }
      dl.PopClipRect();
    }
    dl.AddRect(cell.min(), cell.max(), s.grid);
  }
  drawTitle(dl, s, r, v.title.empty() ? "denoising filmstrip (x_t per step)" : v.title);
  dl.PopClipRect();
}

}  // namespace td::render
