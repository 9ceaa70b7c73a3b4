// Widget id paths for scripted input: a panel calls probe("id") after a widget, which records the
// widget's screen rectangle under "<window title>/<id>" so a test script can click, drag or hover
// it by name (our small stand-in for Dear ImGui Test Engine's ItemClick("Window/Item")).
#pragma once
#include <imgui.h>

#include <map>
#include <string>

#include "renderers/views/view_common.hpp"

namespace td::panels {

// Records the last ImGui item's rectangle under "<current window>/<id>".
void probe(const std::string& id);
// Records an explicit rectangle (custom-drawn areas such as the BEV canvas).
void probeRect(const std::string& id, const td::render::Rect& r);
// The rectangles recorded during the last finished frame (swapProbes at frame end).
const std::map<std::string, td::render::Rect>& probes();
void swapProbes();
// The current window's title (without "##" suffixes).
std::string currentWindowName();

}  // namespace td::panels
