// `trajdiff render`: figures (PNG) and videos (MP4) of views for scenes and checkpoints, off
// screen.
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>

#include "app/args.hpp"
#include "app/commands.hpp"
#include "engine/core/atomic_file.hpp"
#include "engine/core/error.hpp"
#include "engine/core/log.hpp"
#include "renderers/figure/figure.hpp"
#include "renderers/figure/figure_render.hpp"
#include "studio/scene_service.hpp"

namespace td::app {
using namespace td::engine;
namespace fig = td::render::figure;

namespace {
// Runs a recipe: the studio core loads the models and scenes and plans (and scores) each scene,
// the renderers draw it off screen; writes the PNG(s) / the MP4 and returns their paths.
std::vector<std::string> runRecipe(const fig::Recipe& r) {
  const td::studio::RecipePlanner planner(r);
  const auto& tokens = planner.tokens();
  td::render::imgui::OffscreenImGui renderer(r.figure.width, r.figure.height);
  std::vector<std::string> written;
  std::unique_ptr<fig::VideoWriter> video;
  if (!r.video.empty())
    video = std::make_unique<fig::VideoWriter>(r.video, r.figure.width, r.figure.height, r.fps);
  const bool batch = tokens.size() > 1;
  for (size_t ti = 0; ti < tokens.size(); ++ti) {
    const auto f = planner.plan(ti);
    if (!r.out.empty()) {
      const td::render::Image8 img = fig::renderFigure(renderer, r.figure, f.scene, f.runs);
      const std::string path = fig::batchPath(r.out, tokens[ti], batch);
      td::render::writePng(path, img);
      written.push_back(path);
      TD_INFO("render: wrote " << path);
    }
    if (video) {
      if (r.videoMode == "steps") {
        fig::FigureOptions o = r.figure;
        for (int s = 0; s <= f.runs.front().plan.trace.numSteps; ++s) {
          o.step = s;
          video->add(fig::renderFigure(renderer, o, f.scene, f.runs));
        }
      } else {
        video->add(fig::renderFigure(renderer, r.figure, f.scene, f.runs));
      }
    }
  }
  if (video) {
    video->close();
    written.push_back(r.video);
    TD_INFO("render: wrote " << r.video << " (" << video->frames() << " frames)");
  }
  return written;
}

const char* kHelp =
    "usage: trajdiff render (--ckpt A [--ckpt B ...] | --random-init CONFIG) --data DIR\n"
    "                       (--token T [--token T2 ...] | --worst N --eval-csv FILE [--eval-column "
    "score])\n"
    "                       [--view bev|cameras|heatmap|attention|filmstrip|panel-grid ...] "
    "(default bev)\n"
    "                       [--out fig.png] [--video out.mp4 [--video-mode steps|scenes] [--fps "
    "4]]\n"
    "                       [--size WxH] [--step S] [--k K] [--seed N] [--steps S] [--eta E]\n"
    "                       [--noise-scale S (sampling temperature)]\n"
    "                       [--color-by sample|step|score] [--annotations] [--colormap viridis]\n"
    "                       [--bev-span M] [--show-x0] [--attn-module M --attn-layer L --attn-head H|-1\n"
    "                        --attn-query Q --attn-step S | --rollout]\n"
    "                       [--recipe FILE.json] [--save-recipe FILE.json] [--init-seed N]\n"
    "  Renders views of scenes off screen (OSMesa, no display) and writes PNG / MP4.\n"
    "  Several --ckpt give a comparison figure (one column per checkpoint, same scene and seed);\n"
    "  several --view stack views in each column (e.g. --view cameras --view bev).\n"
    "  --recipe reads all of the above from one JSON file (flags given as well override it);\n"
    "  --save-recipe writes the effective recipe so the figure can be redone from one file.\n"
    "  With several scenes, --out gets _<token> before its extension (or put {token} in it).\n"
    "  --random-init CONFIG uses an untrained model of a config (paper|small|tiny|FILE).\n"
    "  Exit codes: 0 ok, 1 bad input (unknown view/token, checkpoint that does not load), 2 bad "
    "usage.\n";

std::vector<std::string> splitCommas(const std::vector<std::string>& vals) {
  std::vector<std::string> out;
  for (const auto& v : vals) {
    size_t start = 0;
    while (start <= v.size()) {
      const size_t comma = v.find(',', start);
      const std::string part =
          v.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      if (!part.empty()) out.push_back(part);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
  }
  return out;
}
}  // namespace

int cmdRender(int argc, char** argv) {
  Args args(argc, argv, 1, {"annotations", "rollout", "show-x0"});
  if (args.help()) {
    std::cout << kHelp;
    return 0;
  }
  args.allowOnly({"ckpt",        "random-init", "init-seed",   "data",        "token",
                  "worst",       "eval-csv",    "eval-column", "view",        "out",
                  "video",       "video-mode",  "fps",         "size",        "step",
                  "k",           "seed",        "steps",       "eta",         "color-by",
                  "annotations", "colormap",    "bev-span",    "attn-module", "attn-layer",
                  "attn-head",   "attn-query",  "attn-step",   "rollout",     "recipe",
                  "save-recipe", "show-x0"});
  fig::Recipe r;
  if (args.has("recipe")) {
    const std::string file = args.get("recipe");
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(readFile(file));
    } catch (const nlohmann::json::exception& e) {
      throw InputError(file, std::string("not valid JSON: ") + e.what());
    }
    r = fig::recipeFromJson(j, file);
  }
  if (args.has("ckpt")) r.checkpoints = args.getAll("ckpt");
  if (args.has("random-init")) r.randomInit = args.get("random-init");
  if (args.has("init-seed")) r.initSeed = uint64_t(args.getInt("init-seed", 0, 0, std::numeric_limits<int>::max()));
  if (args.has("data")) r.data = args.get("data");
  if (args.has("token")) r.tokens = splitCommas(args.getAll("token"));
  if (args.has("worst")) {
    r.worstN = args.getInt("worst", 0);
    if (r.worstN < 1) throw UsageError("--worst needs a positive count");
    if (!args.has("eval-csv")) throw UsageError("--worst needs --eval-csv FILE");
  }
  if (args.has("eval-csv")) r.worstCsv = args.get("eval-csv");
  if (args.has("eval-column")) r.worstColumn = args.get("eval-column");
  if (args.has("view")) r.figure.views = splitCommas(args.getAll("view"));
  if (args.has("out")) r.out = args.get("out");
  if (args.has("video")) r.video = args.get("video");
  if (args.has("video-mode")) r.videoMode = args.get("video-mode");
  if (r.videoMode != "steps" && r.videoMode != "scenes")
    throw UsageError("--video-mode must be steps or scenes");
  if (args.has("fps")) r.fps = args.getDouble("fps", 4);
  if (args.has("size")) {
    const std::string s = args.get("size");
    const auto x = s.find('x');
    try {
      if (x == std::string::npos) throw std::invalid_argument(s);
      r.figure.width = std::stoi(s.substr(0, x));
      r.figure.height = std::stoi(s.substr(x + 1));
    } catch (const std::exception&) {
      throw UsageError("--size must be WxH, e.g. 2048x1024, not '" + s + "'");
    }
  }
  if (args.has("step")) r.figure.step = args.getInt("step", -1);
  if (args.has("k")) r.k = args.getInt("k", 10);
  if (args.has("seed")) r.seed = uint64_t(args.getInt("seed", 0, 0, std::numeric_limits<int>::max()));
  if (args.has("steps")) r.steps = args.getInt("steps", -1);
  if (args.has("eta")) r.eta = args.getDouble("eta", -1);
  if (args.has("noise-scale")) {
    r.noiseScale = args.getDouble("noise-scale", -1);
    if (!(r.noiseScale > 0)) throw UsageError("--noise-scale must be > 0");
  }
  if (args.has("color-by"))
    r.figure.coloring = td::render::parseSampleColoring(args.get("color-by"));
  if (args.has("annotations")) r.figure.annotations = true;
  if (args.has("colormap"))
    r.figure.style.sequential = td::render::parseColormap(args.get("colormap"));
  if (args.has("bev-span"))
    r.figure.bev.span = float(args.getDouble("bev-span", fig::kDefaultBevCamera.span));
  auto& at = r.figure.attention;
  if (args.has("attn-module")) at.module = args.get("attn-module");
  if (args.has("attn-layer")) at.layer = args.getInt("attn-layer", 0);
  if (args.has("attn-head")) at.head = args.getInt("attn-head", -1);
  if (args.has("attn-query")) at.query = args.getInt("attn-query", 0);
  if (args.has("attn-step")) at.step = args.getInt("attn-step", -1);
  if (args.has("rollout")) at.rollout = true;
  if (args.has("show-x0")) r.figure.showX0 = true;
  if (!r.video.empty() && !(r.fps > 0 && r.fps <= 240))  // OpenCV would print its own assertion text
    throw UsageError("--fps must be in (0, 240], got " + std::to_string(r.fps));
  if (r.figure.width < 16 || r.figure.height < 16 || r.figure.width > 16384 ||
      r.figure.height > 16384)
    throw UsageError("--size must be between 16x16 and 16384x16384");
  if (args.has("save-recipe"))
    writeFileAtomic(args.get("save-recipe"), fig::recipeToJson(r).dump(2) + "\n");
  for (const auto& path : runRecipe(r)) std::cout << path << "\n";
  return 0;
}

}  // namespace td::app
