// The studio core, no GL: the typed command queue (order, one field per view command), and the
// Session on a generated tiny dataset with an untrained tiny model: what-if edits scoped to one
// scene, "Reset to logged", the outbox instead of hooks, and what the session says while it waits.
#include <gtest/gtest.h>

#include <cmath>

#include <filesystem>
#include <unistd.h>

#include "app/commands.hpp"
#include "studio/commands.hpp"
#include "studio/session.hpp"
#include "tests/studio/tiny_world.hpp"

namespace fs = std::filesystem;
using namespace td;
namespace cmd = td::studio::cmd;

TEST(CommandQueue, KeepsOrderAndEmptiesOnTake) {
  studio::CommandQueue q;
  EXPECT_TRUE(q.empty());
  q.push(cmd::SelectScene{3});
  q.push(cmd::SetStep{2});
  q.push(cmd::StepBy{-1});
  ASSERT_EQ(q.size(), 3u);
  const auto taken = q.take();
  EXPECT_TRUE(q.empty());
  ASSERT_EQ(taken.size(), 3u);
  EXPECT_EQ(std::get<cmd::SelectScene>(taken[0]).index, 3);
  EXPECT_EQ(std::get<cmd::SetStep>(taken[1]).step, 2);
  EXPECT_EQ(std::get<cmd::StepBy>(taken[2]).delta, -1);
}

TEST(ModelName, RunFolderAndStepOrFileStem) {
  EXPECT_EQ(studio::modelName("random-init:tiny"), "random-init:tiny");
  // A file that is not one of our checkpoints (here: none at all) is named by folder and stem, so
  // two runs' last.ckpt never share a name.
  EXPECT_EQ(studio::modelName("/runs/exp1/last.ckpt"), "exp1/last");
  EXPECT_EQ(studio::modelName("/runs/exp2/last.ckpt"), "exp2/last");
  EXPECT_EQ(studio::randomInitConfig("random-init:small"), "small");
  EXPECT_EQ(studio::randomInitConfig("/a/b.ckpt"), "");
}

namespace {

class SessionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    s_dir = (fs::temp_directory_path() / ("td_studio_session_" + std::to_string(::getpid()))).string();
    fs::remove_all(s_dir);
    generateTinyWorld(s_dir);
  }
  static void TearDownTestSuite() { fs::remove_all(s_dir); }
  static studio::Session::Options options() {
    studio::Session::Options o;
    o.dataDir = s_dir + "/data";
    o.checkpoints = {"random-init:tiny"};
    o.params.k = 3;
    o.params.steps = 2;
    o.params.seed = 1;
    return o;
  }
  static std::string s_dir;
};
std::string SessionTest::s_dir;

}  // namespace

TEST_F(SessionTest, WhatIfOnSceneThreeLeavesSceneFourUntouched) {
  studio::Session s(options());
  ASSERT_TRUE(s.settle());
  // Scenes 3 and 4 as the menu bar counts them (indices 2 and 3).
  ASSERT_GE(s.scenes().size(), 4u);
  EXPECT_TRUE(s.whatIfEdits().empty());
  s.apply(cmd::SelectScene{2});
  ASSERT_TRUE(s.settle());
  const std::string t3 = s.scenes()[2].token, t4 = s.scenes()[3].token;
  ASSERT_TRUE(s.plan(0) && s.plan(0)->run);
  const auto logged3 = s.plan(0)->run;

  studio::PlanParams p = s.params();
  p.command = 0;  // left
  p.k = 2;
  s.apply(cmd::SetParams{p});  // this scene only (the default)
  ASSERT_TRUE(s.settle());
  EXPECT_EQ(s.params().command, 0);
  EXPECT_TRUE(s.whatIfScopedToScene());
  const auto edits = s.whatIfEdits();
  ASSERT_EQ(edits.size(), 2u);
  EXPECT_EQ(edits[0], "command left");
  EXPECT_EQ(edits[1], "K 2");
  ASSERT_TRUE(s.plan(0) && s.plan(0)->run);
  EXPECT_EQ(s.plan(0)->run->plan.k, 2);

  // Scene 4 plans with the session's defaults: logged command, K 3.
  EXPECT_EQ(s.paramsFor(t4).command, -1);
  EXPECT_EQ(s.paramsFor(t4).k, 3);
  s.apply(cmd::SelectScene{3});
  ASSERT_TRUE(s.settle());
  EXPECT_EQ(s.params().command, -1);
  EXPECT_TRUE(s.whatIfEdits().empty());
  ASSERT_TRUE(s.plan(0) && s.plan(0)->run);
  EXPECT_EQ(s.plan(0)->run->plan.k, 3);
  EXPECT_EQ(s.defaults().command, -1);

  // Back on scene 3 the edit is still there; "Reset to logged" returns to the log's inputs and the
  // cached logged plan.
  s.apply(cmd::SelectScene{2});
  ASSERT_TRUE(s.settle());
  EXPECT_EQ(s.params().command, 0);
  s.apply(cmd::ResetToLogged{});
  ASSERT_TRUE(s.settle());
  EXPECT_EQ(s.params().command, -1);
  EXPECT_EQ(s.paramsFor(t3).command, -1);
  EXPECT_FALSE(s.whatIfEdits().empty());  // K 2 stays: only the inputs return to the log
  studio::PlanParams back = s.params();
  back.k = 3;
  s.apply(cmd::SetParams{back});
  ASSERT_TRUE(s.settle());
  EXPECT_TRUE(s.whatIfEdits().empty());
  EXPECT_FALSE(s.whatIfScopedToScene());  // equal to the defaults: no override left
  ASSERT_TRUE(s.plan(0) && s.plan(0)->run);
  EXPECT_EQ(s.plan(0)->run, logged3);  // the cache hit of the first, logged plan

  // "Apply to all scenes" changes the defaults, which scene 4 then uses.
  p = s.params();
  p.command = 2;
  s.apply(cmd::SetParams{p, true});
  EXPECT_EQ(s.defaults().command, 2);
  EXPECT_EQ(s.paramsFor(t4).command, 2);
  EXPECT_FALSE(s.whatIfScopedToScene());
  s.apply(cmd::ResetToLogged{true});
  EXPECT_EQ(s.defaults().command, -1);
  EXPECT_EQ(s.paramsFor(t4).command, -1);
  ASSERT_TRUE(s.settle());
}

namespace {
// The spread of a plan's samples: the mean distance of their last waypoints from the mean one (m).
double endpointSpread(const td::engine::runtime::PlanResult& plan) {
  double mx = 0, my = 0;
  for (int i = 0; i < plan.k; ++i) {
    const float* t = plan.trajectory(i) + size_t(plan.numPoses - 1) * 3;
    mx += t[0] / plan.k, my += t[1] / plan.k;
  }
  double d = 0;
  for (int i = 0; i < plan.k; ++i) {
    const float* t = plan.trajectory(i) + size_t(plan.numPoses - 1) * 3;
    d += std::hypot(t[0] - mx, t[1] - my) / plan.k;
  }
  return d;
}
}  // namespace

TEST_F(SessionTest, WhatIfTemperatureReachesTheSampler) {
  studio::Session s(options());
  ASSERT_TRUE(s.settle());
  ASSERT_TRUE(s.plan(0) && s.plan(0)->run);
  const double atOne = endpointSpread(s.plan(0)->run->plan);
  ASSERT_GT(atOne, 0.0);
  studio::PlanParams p = s.params();
  p.noiseScale = 0.1;
  s.apply(cmd::SetParams{p});
  ASSERT_TRUE(s.settle());
  EXPECT_EQ(s.whatIfEdits(), std::vector<std::string>{"temperature 0.1"});
  ASSERT_TRUE(s.plan(0) && s.plan(0)->run);
  // The same noise draws, scaled by 0.1: the untrained model's samples move closer together.
  EXPECT_LT(endpointSpread(s.plan(0)->run->plan), 0.5 * atOne);
}

TEST_F(SessionTest, ViewCommandsInOneFrameAllApplyAndExportsGoToTheOutbox) {
  studio::Session s(options());
  ASSERT_TRUE(s.settle());
  studio::CommandQueue q;
  // Two panels changing different view settings in the same frame: both changes stand.
  q.push(cmd::SetColoring{render::SampleColoring::kScore});
  q.push(cmd::SetBevCamera{{20.0f, -3.0f, 1000.0f}});
  q.push(cmd::SetAnnotations{true});
  render::figure::AttentionSelection sel;
  sel.module = "qformer.cross";
  sel.head = 1;
  q.push(cmd::SetAttention{sel});
  q.push(cmd::Export{{studio::ExportRequest::Kind::kPng, "/tmp/x.png", {"bev"}, 0}});
  q.push(cmd::CancelExport{});
  s.beginFrame(q, 0);
  EXPECT_TRUE(q.empty());
  EXPECT_EQ(s.view().coloring, render::SampleColoring::kScore);
  EXPECT_FLOAT_EQ(s.view().bev.centreX, 20.0f);
  EXPECT_FLOAT_EQ(s.view().bev.span, 400.0f);  // clamped
  EXPECT_TRUE(s.view().annotations);
  EXPECT_EQ(s.view().attention.head, 1);
  const auto out = s.takeExportRequests();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].path, "/tmp/x.png");
  EXPECT_TRUE(s.takeExportRequests().empty());
  EXPECT_TRUE(s.takeExportCancel());
  EXPECT_FALSE(s.takeExportCancel());
  // The plan of a scorable scene carries the PDM score of every sample at every step.
  const auto* p = s.plan(s.firstPlanModel());
  ASSERT_TRUE(p && p->run);
  ASSERT_EQ(int(p->run->stepScores.size()), p->run->plan.trace.numSteps + 1);
  for (const auto& step : p->run->stepScores) EXPECT_EQ(int(step.size()), p->run->plan.k);
  ASSERT_TRUE(p->scores);
  for (int i = 0; i < p->run->plan.k; ++i)
    EXPECT_FLOAT_EQ(p->run->stepScores.back()[size_t(i)], float(p->scores->samples[size_t(i)].score));
}

TEST_F(SessionTest, AMissingDatasetSaysSoInsteadOfLoadingForever) {
  auto o = options();
  o.dataDir = s_dir + "/no-such-dataset";
  studio::Session s(o);
  ASSERT_TRUE(s.settle());
  ASSERT_FALSE(s.errors().empty());
  EXPECT_NE(s.errors().front().find("no-such-dataset"), std::string::npos) << s.errors().front();
  EXPECT_EQ(s.waitingFor(), "");  // no "loading ..." / "planning ..." under the error
  // An export before any plan is refused with an error, not queued.
  s.apply(cmd::Export{{studio::ExportRequest::Kind::kPng, "/tmp/y.png", {"bev"}, 0}});
  EXPECT_TRUE(s.takeExportRequests().empty());
  EXPECT_NE(s.errors().back().find("no scene"), std::string::npos);
  // Opening a real dataset from the session (File > Open dataset) recovers.
  s.apply(cmd::DismissErrors{});
  s.apply(cmd::OpenDataset{s_dir + "/data"});
  ASSERT_TRUE(s.settle());
  EXPECT_TRUE(s.errors().empty());
  EXPECT_GT(s.scenes().size(), 0u);
  EXPECT_NE(s.firstPlanModel(), -1);
  // Both datasets were remembered for File > Open's recent list, the last one first; random-init
  // models are not files and are not.
  ASSERT_GE(s.recent().size(), 2u);
  EXPECT_EQ(s.recent()[0].kind, "dataset");
  EXPECT_EQ(s.recent()[0].path, s_dir + "/data");
  EXPECT_EQ(s.recent()[1].path, s_dir + "/no-such-dataset");
  for (const auto& r : s.recent()) EXPECT_NE(r.kind, "checkpoint");
}
