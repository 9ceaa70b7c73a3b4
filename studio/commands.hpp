// What a panel (or a key, a script, a test) may ask of the Session: one typed command per request,
// queued during a frame and applied in order, in one place (Session::beginFrame), at the start of
// the next frame. Each command changes one thing, so two panels cannot half-overwrite each other:
// later commands act on the state the earlier ones left.
#pragma once
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "studio/view_state.hpp"

namespace td::studio::cmd {

struct SelectScene { int index = 0; };       // into Session::scenes()
struct StepScene { int delta = 1; };         // +-1 in the browser's visible order
struct SetVisibleOrder { std::vector<int> order; };
struct SetStep { int step = 0; };            // trace entry, clamped to 0..numSteps
struct StepBy { int delta = 1; };
struct TogglePlay {};
struct Highlight { int sample = -1; };       // -1 clears
// What-if: replan with these sampling parameters and inputs, for the current scene only unless
// `allScenes` (then they become the session's defaults, used by every scene and "Evaluate all").
struct SetParams { PlanParams params; bool allScenes = false; };
// What-if: back to the log's inputs (command, speed) for the current scene (or for all).
struct ResetToLogged { bool allScenes = false; };
struct Resume { int model = 0; WaypointEdit edit; };  // a dragged waypoint: denoise from there
struct ClearEdit {};
struct StartEval {};
struct CancelEval {};
struct CancelAll {};
struct OpenDataset { std::string dir; };
struct LoadCheckpoint { std::string source; };  // a path or "random-init:<config>"
struct LoadRun { std::string path; };           // a training run folder or train.jsonl
// View settings, one field per command (two panels changing different ones in a frame both win).
struct SetBevCamera { fig::BevCamera camera; };  // linked zoom/pan; clamped to 4..400 m
struct SetColoring { td::render::SampleColoring coloring; };
struct SetAnnotations { bool show = false; };
struct SetAttention { fig::AttentionSelection selection; };
struct SetShowX0 { bool show = true; };
struct Export { ExportRequest request; };       // PNG, MP4 or recipe of what is on screen
struct CancelExport {};
struct ToggleHelp {};
struct DismissErrors {};

}  // namespace td::studio::cmd

namespace td::studio {

using Command =
    std::variant<cmd::SelectScene, cmd::StepScene, cmd::SetVisibleOrder, cmd::SetStep,
                 cmd::StepBy, cmd::TogglePlay, cmd::Highlight, cmd::SetParams, cmd::ResetToLogged,
                 cmd::Resume, cmd::ClearEdit, cmd::StartEval, cmd::CancelEval, cmd::CancelAll,
                 cmd::OpenDataset, cmd::LoadCheckpoint, cmd::LoadRun, cmd::SetBevCamera, cmd::SetColoring,
                 cmd::SetAnnotations, cmd::SetAttention, cmd::SetShowX0, cmd::Export,
                 cmd::CancelExport, cmd::ToggleHelp, cmd::DismissErrors>;

// The frame's commands, in the order they were pushed.
class CommandQueue {
 public:
  void push(Command c) { m_commands.push_back(std::move(c)); }
  // Hands the commands over (the queue is empty afterwards).
  std::vector<Command> take() { return std::exchange(m_commands, {}); }
  bool empty() const { return m_commands.empty(); }
  size_t size() const { return m_commands.size(); }
  const std::vector<Command>& pending() const { return m_commands; }

 private:
  std::vector<Command> m_commands;
};

}  // namespace td::studio
