// `trajdiff studio`: the interactive workstation (GLFW window, or OSMesa off screen for scripted
// runs), on a dataset and one or more checkpoints.
#include <filesystem>
#include <iostream>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "app/studio_app.hpp"
#include "engine/core/error.hpp"
#include "engine/model/config.hpp"
#include "engine/runtime/planner.hpp"

namespace td::app {
using namespace td::engine;

namespace {
const char* kHelp =
    "usage: trajdiff studio [--data DIR] [--ckpt A] [--ckpt B ...] [--random-init CONFIG]\n"
    "                       [--run RUN_DIR|train.jsonl ...] [--backend glfw|osmesa|auto]\n"
    "                       [--size WxH] [--k K] [--seed N] [--steps S] [--eta E] [--init-seed N]\n"
    "                       [--precision fp32|bf16] [--noise-scale S]\n"
    "                       [--frames N] [--script FILE] [--screenshot OUT.png]\n"
    "                       [--dump-state FILE.json] [--settings-dir DIR | --no-settings]\n"
    "  Opens the workstation: scene browser, cameras, BEV, heatmaps, attention, denoising\n"
    "  timeline, metrics, compare, what-if, training curves, export. Press ? for the shortcuts.\n"
    "  Without --data it opens the demo dataset (out/demo-data, made by `trajdiff demo`; else\n"
    "  data/demo); without a checkpoint the demo checkpoint (assets/demo/trajdiff_small.ckpt), or\n"
    "  an untrained `tiny` model when that is missing (--random-init CONFIG picks another). A bad\n"
    "  dataset or checkpoint shows an error in the window; the app keeps running.\n"
    "  --backend auto picks GLFW when DISPLAY is set, else OSMesa (off screen).\n"
    "  --frames N stops after N frames; --screenshot writes the last one; --script drives\n"
    "  scripted input (see app/studio_script.hpp); --dump-state writes the session state at exit.\n"
    "  --precision bf16 plans in bfloat16 (backbone and products; also a What-if checkbox).\n"
    "  --noise-scale S samples at temperature S: x_T ~ N(0, S^2 I) (default: the checkpoint's, 1 =\n"
    "  the paper's sampler; also a What-if slider).\n"
    "  Layout (imgui.ini) and settings (studio.json) persist in --settings-dir (default\n"
    "  $TD_STUDIO_CONFIG_DIR or ~/.config/trajdiff).\n"
    "  Exit codes: 0 ok, 1 runtime error (no GL context, failed script), 2 bad usage.\n";
}  // namespace

int cmdStudio(int argc, char** argv) {
  Args args(argc, argv, 1, {"no-settings"});
  if (args.help()) {
    std::cout << kHelp;
    return 0;
  }
  args.allowOnly({"data", "ckpt", "random-init", "run", "backend", "size", "k", "seed", "steps",
                  "eta", "precision", "init-seed", "frames", "script", "screenshot", "dump-state",
                  "settings-dir", "no-settings"});
  StudioOptions o;
  o.settingsDir = args.has("no-settings") ? "" : args.get("settings-dir", defaultSettingsDir());
  StudioSettings saved;
  if (!o.settingsDir.empty()) {
    try {
      saved = loadSettings(o.settingsDir);
    } catch (const std::exception& e) {
      std::cerr << "trajdiff studio: " << e.what() << " (ignored)\n";
    }
  }
  o.session.params = saved.params;
  o.width = saved.windowWidth;
  o.height = saved.windowHeight;
  o.session.dataDir = args.get("data", "");
  if (o.session.dataDir.empty()) {
    // The dataset `trajdiff demo` generates (the README's run command), here or in the source tree.
    const std::string src = TD_SOURCE_DIR;
    o.session.dataDir = src + "/data/demo";
    for (const std::string& d : {std::string("out/demo-data"), src + "/out/demo-data",
                                std::string("data/demo")})
      if (std::filesystem::exists(std::filesystem::path(d) / "dataset.json")) {
        o.session.dataDir = d;
        break;
      }
  }
  o.session.checkpoints = args.getAll("ckpt");
  if (args.has("random-init")) o.session.checkpoints.push_back("random-init:" + args.get("random-init"));
  if (o.session.checkpoints.empty()) {
    const auto demo = std::filesystem::path(model::assetsDir()) / "demo" / "trajdiff_small.ckpt";
    o.session.checkpoints.push_back(std::filesystem::exists(demo) ? demo.string()
                                                                  : std::string("random-init:tiny"));
  }
  o.session.runs = args.getAll("run");
  if (args.has("k")) o.session.params.k = args.getInt("k", 10);
  if (o.session.params.k < 1 || o.session.params.k > td::studio::kMaxSamples)
    throw UsageError("--k must be 1.." + std::to_string(td::studio::kMaxSamples));
  if (args.has("seed")) o.session.params.seed = uint64_t(args.getInt("seed", 0));
  if (args.has("steps")) o.session.params.steps = args.getInt("steps", -1);
  if (args.has("eta")) o.session.params.eta = args.getDouble("eta", -1);
  if (args.has("noise-scale")) {
    o.session.params.noiseScale = args.getDouble("noise-scale", -1);
    if (!(o.session.params.noiseScale > 0)) throw UsageError("--noise-scale must be > 0");
  }
  if (args.has("precision"))
    o.session.params.precision = args.getChoice("precision", engine::runtime::precisionNames(), "fp32");
  o.session.initSeed = uint64_t(args.getInt("init-seed", 0));
  o.backend = args.get("backend", "auto");
  if (o.backend != "auto" && o.backend != "glfw" && o.backend != "osmesa")
    throw UsageError("--backend must be glfw, osmesa or auto, not '" + o.backend + "'");
  if (args.has("size")) {
    const std::string s = args.get("size");
    const auto x = s.find('x');
    try {
      if (x == std::string::npos) throw std::invalid_argument(s);
      o.width = std::stoi(s.substr(0, x));
      o.height = std::stoi(s.substr(x + 1));
    } catch (const std::exception&) {
      throw UsageError("--size must be WxH, e.g. 1600x900, not '" + s + "'");
    }
    if (o.width < 64 || o.height < 64 || o.width > 16384 || o.height > 16384)
      throw UsageError("--size must be between 64x64 and 16384x16384");
  }
  o.frames = args.getInt("frames", -1);
  o.script = args.get("script", "");
  o.screenshot = args.get("screenshot", "");
  o.dumpState = args.get("dump-state", "");
  if (!o.screenshot.empty() && o.frames < 0 && o.script.empty())
    throw UsageError("--screenshot needs --frames N or a --script");
  o.fixedDeltaTime = !o.script.empty() || o.frames > 0;
  StudioApp app(o);
  return app.run();
}

}  // namespace td::app
