// Figures off screen (see figure_render.hpp).
#include "renderers/figure/figure_render.hpp"

namespace td::render::figure {

Image8 renderFigure(imgui::OffscreenImGui& r, const FigureOptions& o, const SceneVisual& s,
                    const std::vector<ModelRun>& runs) {
  r.makeCurrent();
  imgui::GlTexture tex;
  if (s.camera.width > 0) tex = imgui::GlTexture(s.camera);
  return r.render(
      o.width, o.height, [&](ImDrawList& dl) { drawFigure(dl, o, s, runs, tex.id()); },
      o.style.background);
}

}  // namespace td::render::figure
