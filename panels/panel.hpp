// The panel base: a panel is one ImGui window that the base opens and closes (Begin → drawContent →
// End, exactly once per frame), drawn from the const studio Session; it pushes typed commands and
// keeps only view-local UI state (scroll, text being typed, a drag in progress).
#pragma once
#include <imgui.h>

#include <memory>
#include <string>
#include <vector>

#include "renderers/views/view_common.hpp"
#include "studio/commands.hpp"
#include "studio/session.hpp"

namespace td::panels {

using td::studio::CommandQueue;
using td::studio::Session;
namespace cmd = td::studio::cmd;
namespace fig = td::render::figure;

// What the app hands every panel for one frame (read only): the scene's camera texture (GL, owned
// by the app), the style, and the previous frame's time for the status bar.
struct PanelContext {
  ImTextureID cameraTexture = nullptr;
  td::render::Style style;
  double frameMs = 0;
};

class Panel {
 public:
  virtual ~Panel() = default;
  // The window title (also the first part of every widget id path, "Scene browser/scene3").
  virtual const char* name() const = 0;
  // The window: placed by the tiling layout (panels/layout.hpp), then Begin, drawContent when it
  // is not collapsed, End (beginPanelWindow / endPanelWindow, panels/canvas.hpp). Does nothing
  // while closed.
  void draw(const Session& s, CommandQueue& q, const PanelContext& ctx);
  bool open = true;

 protected:
  virtual void drawContent(const Session& s, CommandQueue& q, const PanelContext& ctx) = 0;
};

// Every panel of the studio, in menu order (panels/registry.cpp).
std::vector<std::unique_ptr<Panel>> makePanels();

// The always-on parts: the menu bar, the status bar, the what-if banner, the error banner and the
// help overlay. The menu bar's quit and reset-layout items set the flags the app reads.
class FileBrowser;
struct MenuActions {
  bool quit = false;
  bool resetLayout = false;
};
void drawMenuBar(std::vector<std::unique_ptr<Panel>>& panels, const Session& s, CommandQueue& q,
                 FileBrowser& browser, MenuActions& actions);
void drawStatusBar(const Session& s, const PanelContext& ctx);
void drawWhatIfBanner(const Session& s, CommandQueue& q);
void drawErrors(const Session& s, CommandQueue& q);
void drawHelp(const Session& s, CommandQueue& q);

// The keyboard shortcuts the help overlay lists (and the app handles).
struct Shortcut {
  const char* keys;
  const char* action;
};
extern const std::vector<Shortcut> kShortcuts;

}  // namespace td::panels
