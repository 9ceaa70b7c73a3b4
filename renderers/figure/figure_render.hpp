// Figures off screen: drawFigure rendered through OSMesa to RGB (the GL half of renderers/figure).
#pragma once

#include "renderers/figure/figure.hpp"
#include "renderers/imgui/imgui_gl3.hpp"

namespace td::render::figure {

// Off screen: uploads the camera texture and renders the figure to RGB.
Image8 renderFigure(imgui::OffscreenImGui& renderer, const FigureOptions& opt,
                    const SceneVisual& scene, const std::vector<ModelRun>& runs);

}  // namespace td::render::figure
