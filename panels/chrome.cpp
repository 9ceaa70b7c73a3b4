// The always-on parts of the studio window: menu bar (panel toggles), status bar (worker progress,
// plan latency, frame time), error banner and the help overlay listing the shortcuts.
#include <algorithm>
#include <filesystem>
#include <string>

#include "panels/file_browser.hpp"
#include "panels/layout.hpp"
#include "panels/panel.hpp"
#include "panels/probe.hpp"
#include "renderers/imgui/draw_passes.hpp"

namespace td::panels {

const std::vector<Shortcut> kShortcuts = {
    {"Left / Right", "previous / next scene (in the browser's filtered order)"},
    {"Up / Down", "next / previous denoising step"},
    {"Home / End", "first (noise) / last (final plan) step"},
    {"Space", "play / pause the denoising steps"},
    {"Escape", "cancel running work (plans, evaluation)"},
    {"?  or F1", "this help"},
    {"BEV: wheel / right-drag", "zoom about the cursor / pan (linked across BEV views)"},
    {"BEV: click", "highlight the sample under the cursor"},
    {"What if: drag a waypoint", "resume denoising from the current step"},
    {"Ctrl+Q", "quit (layout and settings are saved)"},
};

void drawMenuBar(std::vector<std::unique_ptr<Panel>>& panels, const Session& s, CommandQueue& q,
                 FileBrowser& browser, MenuActions& actions) {
  if (!ImGui::BeginMainMenuBar()) return;
  if (ImGui::BeginMenu("File")) {
    // Each browser starts where the last thing of its kind was (or the dataset's folder).
    auto startOf = [&](const char* kind) {
      for (const auto& r : s.recent())
        if (r.kind == kind) return std::filesystem::path(r.path).parent_path().string();
      return s.dataDir().empty() ? std::string() : std::filesystem::path(s.dataDir()).parent_path().string();
    };
    if (ImGui::MenuItem("Open dataset...")) browser.open(FileBrowser::Kind::kDataset, startOf("dataset"));
    if (ImGui::MenuItem("Open checkpoint..."))
      browser.open(FileBrowser::Kind::kCheckpoint, startOf("checkpoint"));
    if (ImGui::MenuItem("Open run...")) browser.open(FileBrowser::Kind::kRun, startOf("run"));
    if (ImGui::BeginMenu("Recent", !s.recent().empty())) {
      for (const auto& r : s.recent()) {
        if (!ImGui::MenuItem((r.kind + "  " + r.path).c_str())) continue;
        if (r.kind == "dataset") q.push(cmd::OpenDataset{r.path});
        if (r.kind == "checkpoint") q.push(cmd::LoadCheckpoint{r.path});
        if (r.kind == "run") q.push(cmd::LoadRun{r.path});
      }
      ImGui::EndMenu();
    }
    ImGui::Separator();
    if (ImGui::MenuItem("Evaluate all scenes")) q.push(cmd::StartEval{});
    if (ImGui::MenuItem("Cancel work", "Esc")) q.push(cmd::CancelAll{});
    if (ImGui::MenuItem("Quit", "Ctrl+Q")) actions.quit = true;
    ImGui::EndMenu();
  }
  if (ImGui::BeginMenu("View")) {
    for (auto& p : panels) ImGui::MenuItem(p->name(), nullptr, &p->open);
    ImGui::Separator();
    if (ImGui::MenuItem("Reset layout")) actions.resetLayout = true;
    ImGui::EndMenu();
  }
  if (ImGui::MenuItem("Help (?)")) q.push(cmd::ToggleHelp{});
  probe("help");
  if (const auto* row = s.currentRow())
    ImGui::TextDisabled("  scene %d/%d  %s  %s  step %d/%d", s.sceneIndex() + 1,
                        int(s.scenes().size()), row->token.c_str(), row->scenario.c_str(), s.step(),
                        s.numSteps());
  ImGui::EndMainMenuBar();
}

void drawStatusBar(const Session& s, const PanelContext& ctx) {
  const ImGuiIO& io = ImGui::GetIO();
  const float h = statusBarHeight();
  ImGui::SetNextWindowPos({0, io.DisplaySize.y - h});
  ImGui::SetNextWindowSize({io.DisplaySize.x, h});
  // The background and the border drawn here instead of by ImGui: the background as the frame's
  // clear colour (skipped when nothing lies beneath, renderers/imgui/draw_passes.hpp), the border
  // as whole pixel rows and columns inside the window. ImGui's anti-aliased border reaches half a
  // pixel into the panels above, which then would lie on top of it.
  ImGui::PushStyleVar(ImGuiStyleVar_WindowBorderSize, 0.0f);
  ImGui::Begin("##status", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove |
                   ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoFocusOnAppearing |
                   ImGuiWindowFlags_NoBringToFrontOnFocus | ImGuiWindowFlags_NoBackground);
  ImGui::PopStyleVar();
  {
    ImDrawList* dl = ImGui::GetWindowDrawList();
    const ImVec2 p = ImGui::GetWindowPos(), sz = ImGui::GetWindowSize();
    const ImVec2 q{p.x + sz.x, std::min(p.y + sz.y, io.DisplaySize.y)};
    dl->PushClipRect(p, q, false);  // the window's whole rectangle, not its content region
    td::render::imgui::beginClearColouredBackground(*dl);
    dl->AddRectFilled(p, q, ImGui::GetColorU32(ImGuiCol_WindowBg));
    td::render::imgui::endClearColouredBackground(*dl);
    const ImU32 border = ImGui::GetColorU32(ImGuiCol_Border);
    dl->AddRectFilled(p, {q.x, p.y + 1}, border);
    dl->AddRectFilled({p.x, p.y + 1}, {p.x + 1, q.y}, border);
    dl->AddRectFilled({q.x - 1, p.y + 1}, q, border);
    dl->PopClipRect();
  }
  const auto w = s.workerStatus();
  if (!w.running.empty()) {
    ImGui::ProgressBar(float(w.progress), ImVec2(120, 0));
    ImGui::SameLine();
    ImGui::Text("%s (+%zu queued)", w.running.c_str(), w.queued);
  } else {
    ImGui::TextDisabled("idle");
  }
  ImGui::SameLine(io.DisplaySize.x * 0.45f);
  std::string models;
  for (const auto& m : s.models())
    models += m.name + (m.loading ? " (loading)" : !m.error.empty() ? " (error)" : "") + "  ";
  ImGui::Text("%s| plan %.0f ms | frame %.1f ms | cache %zu", models.c_str(), s.lastPlanLatencyMs(),
              ctx.frameMs, s.cachedPlans());
  if (const std::string wait = s.waitingFor(); !wait.empty()) {
    ImGui::SameLine();
    ImGui::TextDisabled("| %s", wait.c_str());
  }
  ImGui::End();
}

void drawWhatIfBanner(const Session& s, CommandQueue& q) {
  const auto edits = s.whatIfEdits();
  if (edits.empty()) return;
  std::string line;
  for (const auto& e : edits) line += (line.empty() ? "" : ", ") + e;
  const ImGuiIO& io = ImGui::GetIO();
  ImGui::SetNextWindowPos({io.DisplaySize.x * 0.5f, menuBarHeight() + 4}, ImGuiCond_Always,
                          {0.5f, 0});
  ImGui::SetNextWindowBgAlpha(0.92f);
  ImGui::PushStyleColor(ImGuiCol_WindowBg, IM_COL32(90, 70, 10, 240));
  ImGui::Begin("##whatif", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoSavedSettings |
                   ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoFocusOnAppearing);
  ImGui::Text("What if (%s): %s", s.whatIfScopedToScene() ? "this scene" : "all scenes",
              line.c_str());
  ImGui::SameLine();
  if (ImGui::SmallButton("Reset to logged")) q.push(cmd::ResetToLogged{!s.whatIfScopedToScene()});
  probe("whatif-reset");
  ImGui::End();
  ImGui::PopStyleColor();
}

void drawErrors(const Session& s, CommandQueue& q) {
  if (s.errors().empty()) return;
  const ImGuiIO& io = ImGui::GetIO();
  ImGui::SetNextWindowPos({io.DisplaySize.x * 0.5f, 40}, ImGuiCond_Always, {0.5f, 0});
  ImGui::SetNextWindowSize({std::min(900.0f, io.DisplaySize.x - 40), 0});
  ImGui::PushStyleColor(ImGuiCol_WindowBg, IM_COL32(90, 20, 20, 235));
  ImGui::Begin("Errors", nullptr,
               ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_NoSavedSettings |
                   ImGuiWindowFlags_AlwaysAutoResize);
  for (const auto& e : s.errors()) ImGui::TextWrapped("%s", e.c_str());
  if (ImGui::Button("Dismiss")) q.push(cmd::DismissErrors{});
  probe("dismiss");
  ImGui::End();
  ImGui::PopStyleColor();
}

void drawHelp(const Session& s, CommandQueue& q) {
  if (!s.helpVisible()) return;
  const ImGuiIO& io = ImGui::GetIO();
  ImGui::SetNextWindowPos({io.DisplaySize.x * 0.5f, io.DisplaySize.y * 0.5f}, ImGuiCond_Always,
                          {0.5f, 0.5f});
  bool open = true;
  ImGui::Begin("Keyboard shortcuts", &open,
               ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoSavedSettings |
                   ImGuiWindowFlags_NoCollapse);
  if (ImGui::BeginTable("keys", 2, ImGuiTableFlags_RowBg)) {
    for (const auto& k : kShortcuts) {
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(k.keys);
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(k.action);
    }
    ImGui::EndTable();
  }
  ImGui::End();
  if (!open) q.push(cmd::ToggleHelp{});
}

}  // namespace td::panels
