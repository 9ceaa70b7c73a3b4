// The panel interface: a panel draws one ImGui window from the const Session and pushes Intents;
// it keeps only view-local state. PanelContext carries what several panels share for one frame.
#pragma once
#include <imgui.h>

#include <memory>
#include <string>
#include <vector>

#include "app/session.hpp"
#include "renderers/views/bev_view.hpp"

namespace td::panels {

using td::app::Intents;
using td::app::Session;

// Per-frame context the app hands every panel: the scene's camera texture (GL, owned by the app),
// the BEV camera linked across the BEV, compare and what-if panels, and view styling.
struct PanelContext {
  ImTextureID cameraTexture = nullptr;
  float bevCentreX = 12.0f, bevCentreY = 0.0f, bevSpan = 64.0f;  // linked zoom/pan
  td::render::SampleColoring coloring = td::render::SampleColoring::kSample;
  bool annotations = false;
  td::render::Style style;
  double frameMs = 0;  // the previous frame's time, for the status bar
};

class Panel {
 public:
  virtual ~Panel() = default;
  // The window title (also the first part of every widget id path, "Scene browser/scene3").
  virtual const char* name() const = 0;
  virtual void draw(const Session& s, Intents& in, PanelContext& ctx) = 0;
  bool open = true;
};

// Every panel of the studio, in menu order (panels/registry.cpp).
std::vector<std::unique_ptr<Panel>> makePanels();

// The always-on parts: the menu bar, the status bar, the error banner and the help overlay.
void drawMenuBar(std::vector<std::unique_ptr<Panel>>& panels, const Session& s, Intents& in,
                 bool& quit);
void drawStatusBar(const Session& s, const PanelContext& ctx);
void drawErrors(const Session& s, Intents& in);
void drawHelp(const Session& s, Intents& in);

// The keyboard shortcuts the help overlay lists (and the app handles).
struct Shortcut {
  const char* keys;
  const char* action;
};
extern const std::vector<Shortcut> kShortcuts;

}  // namespace td::panels
