// Studio frame-time benchmark: the real StudioApp (OSMesa off screen, or a GLFW window under
// xvfb-run) at 1600x900 on the demo dataset + demo checkpoint, K = 10, the plan computed once
// (cache warm), then the denoising step scrubbed every frame; prints the median / p90 frame time
// (wall and UI-thread CPU, ImGui build + GL render + glFinish), a per-panel breakdown, the plan
// latency of the `small` preset (K = 10, 20 steps) as the status bar shows it, and the UI frame
// time while an MP4 export runs on the export thread. Output: one JSON object on stdout.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "app/studio_app.hpp"
#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "panels/render_cache.hpp"

namespace fs = std::filesystem;
using namespace td;

namespace {

const char* kHelp =
    "usage: bench_studio [--data DIR] [--ckpt FILE] [--backend osmesa|glfw] [--size WxH]\n"
    "                    [--k K] [--frames N] [--warmup N] [--plans N] [--export-frames]\n"
    "                    [--close PANEL,PANEL] [--no-cache] [--gen-data] [--json FILE]\n"
    "  Frame time of the studio while scrubbing the denoising step (cache warm). Defaults: the\n"
    "  demo dataset out/demo-data (a 1-log `small` dataset is generated into a temp dir when it\n"
    "  is missing, or with --gen-data), assets/demo/trajdiff_small.ckpt, osmesa, 1600x900, K 10, 240 frames after 30\n"
    "  warm-up frames, 5 plan-latency samples. The glfw backend needs a display (xvfb-run).\n"
    "  --export-frames also times UI frames while an MP4 export of the scene runs.\n"
    "  --no-cache draws every canvas straight into the window (panels/render_cache.hpp off).\n"
    "  cold_frame_ms: the first visit of each step (render-cache misses).\n";

struct Summary {
  double median = 0, p90 = 0, mean = 0, min = 0, max = 0;
};
Summary summarise(std::vector<double> v) {
  Summary s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto q = [&](double f) {
    return v[std::min(v.size() - 1, size_t(f * double(v.size() - 1) + 0.5))];
  };
  s.median = q(0.5);
  s.p90 = q(0.9);
  s.min = v.front();
  s.max = v.back();
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / double(v.size());
  return s;
}
nlohmann::json toJson(const Summary& s) {
  auto r = [](double x) { return std::round(x * 1000.0) / 1000.0; };
  return {{"median", r(s.median)},
          {"p90", r(s.p90)},
          {"mean", r(s.mean)},
          {"min", r(s.min)},
          {"max", r(s.max)}};
}

int callCommand(int (*fn)(int, char**), std::vector<std::string> args) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  return fn(int(args.size()), argv.data());
}

std::string loadAverage() {
  try {
    const std::string s = engine::readFile("/proc/loadavg");
    return s.substr(0, s.find(' ', s.find(' ', s.find(' ') + 1) + 1));
  } catch (const std::exception&) {
    return "?";
  }
}

}  // namespace

int main(int argc, char** argv) {
  try {
    app::Args args(argc, argv, 1, {"export-frames", "no-cache", "gen-data"});
    if (args.help()) {
      std::cout << kHelp;
      return 0;
    }
    args.allowOnly({"data", "ckpt", "backend", "size", "k", "frames", "warmup", "plans",
                    "export-frames", "json", "close", "no-cache", "gen-data"});
    const std::string src = TD_SOURCE_DIR;
    std::string data = args.get("data", "");
    std::string tmp;
    if (data.empty() && !args.has("gen-data")) {
      for (const std::string& c : {std::string("out/demo-data"), src + "/out/demo-data"})
        if (fs::exists(fs::path(c) / "dataset.json")) {
          data = c;
          break;
        }
    }
    if (data.empty()) {
      tmp =
          (fs::temp_directory_path() / ("td_bench_studio_" + std::to_string(::getpid()))).string();
      data = tmp + "/data";
      std::cerr << "bench_studio: no demo dataset; generating a 1-log small dataset in " << data
                << "\n";
      // gen prints its summary on stdout; stdout is this benchmark's JSON, so it goes to stderr.
      std::streambuf* out = std::cout.rdbuf(std::cerr.rdbuf());
      const int rc = callCommand(app::cmdGen, {"gen", "--out", data, "--logs", "1", "--seed", "2026",
                                               "--config", "small", "--split-ratios", "1,0,0", "--quiet"});
      std::cout.rdbuf(out);
      if (rc != 0) throw engine::Error("dataset generation failed");
    }
    const std::string ckpt = args.get("ckpt", src + "/assets/demo/trajdiff_small.ckpt");
    app::StudioOptions o;
    o.backend = args.get("backend", "osmesa");
    o.width = 1600, o.height = 900;
    if (args.has("size")) {
      const std::string s = args.get("size");
      const auto x = s.find('x');
      if (x == std::string::npos) throw engine::UsageError("--size must be WxH");
      o.width = std::stoi(s.substr(0, x));
      o.height = std::stoi(s.substr(x + 1));
    }
    o.session.dataDir = data;
    o.session.checkpoints = {ckpt};
    o.session.params.k = args.getInt("k", 10);
    o.finishGl = true;
    o.fixedDeltaTime = true;
    const int frames = args.getInt("frames", 240), warmup = args.getInt("warmup", 30);
    const int plans = args.getInt("plans", 5);

    if (args.has("no-cache")) panels::RenderCache::setEnabled(false);
    app::StudioApp a(o);
    td::studio::Session& s = a.session();
    // --close A,B: those panels closed (what each one costs is the difference).
    const std::string close = "," + args.get("close", "") + ",";
    for (auto& p : a.panels())
      if (close.find("," + std::string(p->name()) + ",") != std::string::npos) p->open = false;
    // Cache warm: the plan of the first scene computed once before the clock runs.
    for (int i = 0; i < 3; ++i) a.frame();
    if (!s.settle(600)) throw engine::Error("the first plan did not finish in 600 s");
    a.frame();
    if (!s.errors().empty()) throw engine::Error("studio errors: " + s.errors().front());
    const int n = s.numSteps();
    if (n <= 0) throw engine::Error("no plan to scrub");

    std::vector<double> total, cpu, sessionMs, build, render, present, verts, calls, cold, copied,
        skipped, windows;
    std::map<std::string, std::vector<double>> panels;
    for (int f = 0; f < warmup + frames; ++f) {
      a.commands().push(td::studio::cmd::SetStep{f % (n + 1)});  // scrub: a new step every frame
      a.frame();
      if (f < n) cold.push_back(a.lastProfile().total);  // steps 0..n-1 drawn the first time
      if (f < warmup) continue;
      const auto& p = a.lastProfile();
      total.push_back(p.total);
      cpu.push_back(p.cpu);
      sessionMs.push_back(p.session);
      build.push_back(p.build);
      render.push_back(p.render);
      present.push_back(p.present);
      verts.push_back(p.vertices);
      calls.push_back(p.drawCalls);
      copied.push_back(p.imagesCopied);
      skipped.push_back(p.backgroundsSkipped);
      windows.push_back(p.windowsCopied);
      for (const auto& [name, ms] : p.panels) panels[name].push_back(ms);
    }
    nlohmann::json out;
    out["backend"] = a.backendName();
    out["gl_renderer"] = a.glRenderer();
    out["size"] = std::to_string(o.width) + "x" + std::to_string(o.height);
    out["data"] = data;
    out["ckpt"] = ckpt;
    out["k"] = o.session.params.k;
    out["num_steps"] = n;
    out["frames"] = frames;
    out["load_average_before"] = loadAverage();
    out["frame_ms"] = toJson(summarise(total));
    out["frame_cpu_ms"] = toJson(summarise(cpu));
    out["cold_frame_ms"] = toJson(summarise(cold));
    out["render_cache"] = panels::RenderCache::enabled();
    out["session_ms"] = toJson(summarise(sessionMs));
    out["build_ms"] = toJson(summarise(build));
    out["render_ms"] = toJson(summarise(render));
    out["present_ms"] = toJson(summarise(present));
    out["vertices"] = summarise(verts).median;
    out["draw_calls"] = summarise(calls).median;
    out["images_copied"] = summarise(copied).median;
    out["backgrounds_skipped"] = summarise(skipped).median;
    out["windows_copied"] = summarise(windows).median;
    nlohmann::json pj;
    for (const auto& [name, v] : panels) pj[name] = toJson(summarise(v));
    out["panel_ms"] = pj;

    // Plan latency as the status bar shows it: `small`, K = 10, 20 DDIM steps, new seeds (cache
    // misses), wall time of the planner call on the worker thread.
    std::vector<double> lat;
    for (int i = 0; i < plans; ++i) {
      td::studio::PlanParams p = s.params();
      p.k = 10;
      p.steps = 20;
      p.seed = 1000 + uint64_t(i);
      a.commands().push(td::studio::cmd::SetParams{p, true});
      a.frame();
      if (!s.settle(600)) throw engine::Error("a plan did not finish in 600 s");
      a.frame();
      lat.push_back(s.lastPlanLatencyMs());
    }
    out["plan_latency_ms"] = toJson(summarise(lat));
    out["plan_latency_samples"] = lat;

    if (args.has("export-frames")) {
      // UI frames while the export thread renders and encodes the scene's denoising MP4.
      const std::string video = (fs::temp_directory_path() /
                                 ("td_bench_studio_" + std::to_string(::getpid()) + ".mp4")).string();
      a.commands().push(td::studio::cmd::Export{
          {td::studio::ExportRequest::Kind::kVideo, video, {"bev"}, 4}});
      std::vector<double> during, gate;
      const auto t0 = std::chrono::steady_clock::now();
      a.frame();
      for (int f = 0; f < 100000; ++f) {
        a.commands().push(td::studio::cmd::SetStep{f % (n + 1)});
        a.frame();
        if (!s.exportStatus().running) break;
        during.push_back(a.lastProfile().total);
        gate.push_back(a.lastProfile().waitGate);
      }
      out["export_seconds"] =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      out["export_ui_frame_ms"] = toJson(summarise(during));
      out["export_ui_frames"] = during.size();
      out["export_ui_wait_gate_ms"] = toJson(summarise(gate));
      out["export_error"] = s.exportStatus().lastError;
      std::error_code ec;
      out["export_bytes"] = fs::file_size(video, ec);
      fs::remove(video, ec);
    }
    out["load_average_after"] = loadAverage();
    const std::string text = out.dump(2) + "\n";
    std::cout << text;
    if (args.has("json")) engine::writeFileAtomic(args.get("json"), text);
    if (!tmp.empty()) fs::remove_all(tmp);
    return 0;
  } catch (const engine::UsageError& e) {
    std::cerr << "bench_studio: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "bench_studio: " << e.what() << "\n";
    return 1;
  }
}
