// Draw passes (renderers/imgui/draw_passes.hpp) and nearest font sampling on OSMesa: a frame drawn
// with the passes has exactly the pixels of the same frame drawn by the backend alone; which
// backgrounds are dropped and which images are copied, on hand-placed geometry.
#include <gtest/gtest.h>
#include <imgui.h>

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "renderers/gl/gl_api.hpp"
#include "renderers/gl/gl_context.hpp"
#include "renderers/imgui/draw_passes.hpp"
#include "renderers/imgui/imgui_gl3.hpp"

using namespace td::render;

namespace {

constexpr int kW = 96, kH = 64;
const ImVec4 kClear{0.2f, 0.4f, 0.6f, 1.0f};  // 51, 102, 153: exact in 8 bits

// An OSMesa context with an ImGui context and the GL3 backend, the font built.
class Gl {
 public:
  Gl() {
    gl::ContextOptions o;
    o.width = kW, o.height = kH;
    m_gl = gl::makeOsmesaContext(o);
    m_gl->makeCurrent();
    m_imgui = ImGui::CreateContext();
    ImGui::SetCurrentContext(m_imgui);
    ImGui::GetIO().IniFilename = nullptr;
    ImGui::GetIO().Fonts->AddFontDefault();
    ImGui::GetIO().DisplaySize = ImVec2(kW, kH);
    EXPECT_TRUE(imgui::gl3Init("#version 330 core"));
    imgui::gl3NewFrame();
    ImGui::NewFrame();  // builds the font atlas; the draw lists below use its shared data
    ImGui::EndFrame();
  }
  ~Gl() {
    m_gl->makeCurrent();
    ImGui::SetCurrentContext(m_imgui);
    imgui::gl3Shutdown();
    ImGui::DestroyContext(m_imgui);
  }
  // A draw list with the flags ImGui gives a window's list from the current style.
  std::unique_ptr<ImDrawList> list() {
    auto l = std::make_unique<ImDrawList>(ImGui::GetDrawListSharedData());
    l->_ResetForNewFrame();
    const ImGuiStyle& st = ImGui::GetStyle();
    l->Flags = ImDrawListFlags_AllowVtxOffset | ImDrawListFlags_AntiAliasedLines |
               ImDrawListFlags_AntiAliasedFill |
               (st.AntiAliasedLinesUseTex ? ImDrawListFlags_AntiAliasedLinesUseTex : 0);
    l->PushTextureID(ImGui::GetIO().Fonts->TexID);
    l->PushClipRect({0, 0}, {float(kW), float(kH)});
    return l;
  }
  // Clears, runs `passes` (if any) and draws `lists` through the backend; returns RGBA.
  std::vector<uint8_t> draw(const std::vector<ImDrawList*>& lists, imgui::OpaqueImageCopier* copier,
                            int* copied = nullptr, int* dropped = nullptr) {
    std::vector<std::unique_ptr<ImDrawList>> clones;
    std::vector<ImDrawList*> ptrs;
    for (ImDrawList* l : lists) {
      clones.emplace_back(l->CloneOutput());
      clones.back()->_OwnerName = l->_OwnerName;  // the window's name (CloneOutput drops it)
      ptrs.push_back(clones.back().get());
    }
    ImDrawData d;
    d.Valid = true;
    d.CmdLists = ptrs.data();
    d.CmdListsCount = int(ptrs.size());
    for (auto* l : ptrs) d.TotalVtxCount += l->VtxBuffer.Size, d.TotalIdxCount += l->IdxBuffer.Size;
    d.DisplayPos = {0, 0};
    d.DisplaySize = {float(kW), float(kH)};
    d.FramebufferScale = {1, 1};
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glViewport(0, 0, kW, kH);
    glDisable(GL_SCISSOR_TEST);
    glClearColor(kClear.x, kClear.y, kClear.z, kClear.w);
    glClear(GL_COLOR_BUFFER_BIT);
    if (copier) {
      const int n = imgui::dropRedundantBackgrounds(d);
      if (dropped) *dropped = n;
      const int c = copier->copyOpaqueImagesFirst(d);
      if (copied) *copied = c;
    }
    imgui::gl3RenderDrawData(&d);
    return m_gl->readRgba();
  }

 private:
  std::unique_ptr<gl::GlContext> m_gl;
  ImGuiContext* m_imgui = nullptr;
};

// A 20x12 RGBA texture, rows top-down: a colour per quadrant, so any flip or shift shows.
GLuint quadrantTexture() {
  std::vector<uint8_t> px(20 * 12 * 4);
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 20; ++x) {
      uint8_t* p = &px[size_t(y * 20 + x) * 4];
      p[0] = x < 10 ? 250 : 10;
      p[1] = y < 6 ? 240 : 20;
      p[2] = uint8_t(x * 12);
      p[3] = 255;
    }
  GLuint t = 0;
  glGenTextures(1, &t);
  glBindTexture(GL_TEXTURE_2D, t);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, 20, 12, 0, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
  return t;
}

ImTextureID id(GLuint t) {
  return reinterpret_cast<ImTextureID>(static_cast<intptr_t>(t));
}

std::array<int, 3> pixel(const std::vector<uint8_t>& rgba, int x, int y) {
  const uint8_t* p = &rgba[size_t(y * kW + x) * 4];
  return {p[0], p[1], p[2]};
}

TEST(DrawPasses, OpaqueImagesCopiedFirstGiveTheSamePixels) {
  Gl gl;
  const GLuint tex = quadrantTexture();
  // List 1: a blended rectangle at (60..90, 30..60) and, over nothing, image A at (2, 3); image B
  // at (64, 40), over the rectangle (so it must stay in order); image C at (40, 20) cut by a clip
  // rectangle; image D at a fractional position (drawn as a quad).
  auto a = gl.list();
  a->AddRectFilled({60, 30}, {90, 60}, IM_COL32(255, 0, 255, 128));
  imgui::addOpaqueImage(*a, id(tex), {2, 3}, 20, 12);
  imgui::addOpaqueImage(*a, id(tex), {64, 40}, 20, 12);
  a->PushClipRect({44, 20}, {56, 28}, true);
  imgui::addOpaqueImage(*a, id(tex), {40, 20}, 20, 12);
  a->PopClipRect();
  imgui::addOpaqueImage(*a, id(tex), {2.5f, 40}, 20, 12);
  // List 2, drawn later: text over image A.
  auto b = gl.list();
  b->AddText({4, 4}, IM_COL32(255, 255, 255, 255), "Ab");
  imgui::OpaqueImageCopier copier;
  int copied = -1;
  const auto plain = gl.draw({a.get(), b.get()}, nullptr);
  const auto passed = gl.draw({a.get(), b.get()}, &copier, &copied);
  EXPECT_EQ(copied, 2);  // A and C; B lies on the rectangle, D is not on whole pixels
  EXPECT_EQ(plain, passed);
  // Upright and unshifted: image A's quadrants, and the text over it.
  EXPECT_EQ(pixel(passed, 2 + 19, 3 + 11), (std::array<int, 3>{10, 20, 228}));  // bottom right
  EXPECT_EQ(pixel(passed, 2 + 1, 3 + 10), (std::array<int, 3>{250, 20, 12}));   // bottom left
  EXPECT_EQ(pixel(passed, 2 + 19, 3 + 0), (std::array<int, 3>{10, 240, 228}));  // top right
  // C only inside its clip rectangle; outside it the clear colour.
  EXPECT_EQ(pixel(passed, 45, 21), (std::array<int, 3>{250, 240, 60}));
  EXPECT_EQ(pixel(passed, 42, 21), pixel(plain, 42, 21));
  EXPECT_EQ(pixel(passed, 42, 21), (std::array<int, 3>{51, 102, 153}));
  GLuint t = tex;
  glDeleteTextures(1, &t);
}

TEST(DrawPasses, BackgroundsWithOnlyTheClearBeneathAreDropped) {
  Gl gl;
  const ImU32 clear = ImGui::ColorConvertFloat4ToU32(kClear);
  // Window 1 (0..48 x 0..40): a grip-like triangle (anti-aliased: its fringe reaches half a pixel
  // out) in its corner, then its background around the corner square 36..48 x 28..40.
  auto w1 = gl.list();
  w1->AddTriangleFilled({47, 30}, {47, 39}, {38, 39}, IM_COL32(0, 255, 0, 255));
  imgui::beginClearColouredBackground(*w1);
  w1->AddRectFilled({0, 0}, {36, 40}, clear);   // left of the corner square
  w1->AddRectFilled({36, 0}, {48, 28}, clear);  // above it
  imgui::endClearColouredBackground(*w1);
  w1->AddText({2, 2}, IM_COL32(255, 255, 255, 255), "w1");
  // Window 2 touches window 1 along x = 48 (shares an edge, no area): dropped too.
  auto w2 = gl.list();
  imgui::beginClearColouredBackground(*w2);
  w2->AddRectFilled({48, 0}, {96, 40}, clear);
  imgui::endClearColouredBackground(*w2);
  // Window 3 floats over window 1's text: its background must stay.
  auto w3 = gl.list();
  imgui::beginClearColouredBackground(*w3);
  w3->AddRectFilled({0, 0}, {30, 20}, clear);
  imgui::endClearColouredBackground(*w3);
  // Window 4 lies under the grip triangle's bounding box but not under the triangle.
  auto w4 = gl.list();
  imgui::beginClearColouredBackground(*w4);
  w4->AddRectFilled({38, 30}, {40, 32}, clear);
  imgui::endClearColouredBackground(*w4);
  imgui::OpaqueImageCopier copier;
  int dropped = -1;
  const auto plain = gl.draw({w1.get(), w2.get(), w3.get(), w4.get()}, nullptr);
  const auto passed = gl.draw({w1.get(), w2.get(), w3.get(), w4.get()}, &copier, nullptr, &dropped);
  EXPECT_EQ(dropped, 3);  // w1, w2 and w4; w3 covers w1's text
  EXPECT_EQ(plain, passed);
  EXPECT_EQ(pixel(passed, 4, 4), pixel(passed, 90, 50));  // w3 hides the text: the clear colour
}

TEST(DrawPasses, UnchangedWindowsAreCopiedFromTexturesWithTheSamePixels) {
  Gl gl;
  const GLuint tex = quadrantTexture();
  auto window = [&](const char* name, const char* text, float x) {
    auto l = gl.list();
    l->_OwnerName = name;
    l->AddRectFilled({x, 2}, {x + 40, 14}, IM_COL32(200, 60, 30, 160));
    l->AddText({x + 2, 2}, IM_COL32(255, 255, 255, 255), text);
    l->AddCircleFilled({x + 30, 30}, 6.5f, IM_COL32(0, 200, 255, 200));
    return l;
  };
  // "A" with a child window list "A/list" (drawn after it), "B" beside it, "C" with an image (not
  // cached: its texture could change under the same id), "D" over A's rectangle (not cached).
  auto a = window("A", "ab", 2);
  auto child = window("A/list", "cd", 6);
  auto b = window("B", "ef", 50);
  auto c = gl.list();
  c->_OwnerName = "C";
  imgui::addOpaqueImage(*c, id(tex), {60, 44}, 20, 12);
  c->AddText({62, 46}, IM_COL32(0, 0, 0, 255), "g");
  auto d = window("D", "h", 10);
  imgui::OpaqueImageCopier copier;
  copier.cacheUnchangedWindows(true, kClear);
  const std::vector<ImDrawList*> frame = {a.get(), child.get(), b.get(), c.get(), d.get()};
  const auto plain = gl.draw(frame, nullptr);
  int copied = -1;
  EXPECT_EQ(gl.draw(frame, &copier, &copied), plain);  // first sight: drawn
  EXPECT_EQ(copier.windowsCopied(), 0);
  EXPECT_EQ(copied, 1);                                // C's image
  EXPECT_EQ(gl.draw(frame, &copier, &copied), plain);  // unchanged: A (with its child) and B copied
  EXPECT_EQ(copier.windowsCopied(), 2);
  EXPECT_EQ(gl.draw(frame, &copier, &copied), plain);  // from the same textures
  EXPECT_EQ(copier.windowsCopied(), 2);
  // B's text changes: drawn this frame, copied again from the next one, with its new pixels.
  auto b2 = window("B", "EF", 50);
  const std::vector<ImDrawList*> frame2 = {a.get(), child.get(), b2.get(), c.get(), d.get()};
  const auto plain2 = gl.draw(frame2, nullptr);
  EXPECT_NE(plain2, plain);
  EXPECT_EQ(gl.draw(frame2, &copier, &copied), plain2);
  EXPECT_EQ(copier.windowsCopied(), 1);
  EXPECT_EQ(gl.draw(frame2, &copier, &copied), plain2);
  EXPECT_EQ(copier.windowsCopied(), 2);
  copier.cacheUnchangedWindows(false, kClear);
  EXPECT_EQ(gl.draw(frame2, &copier, &copied), plain2);
  EXPECT_EQ(copier.windowsCopied(), 0);
  GLuint t = tex;
  glDeleteTextures(1, &t);
}

TEST(DrawPasses, NearestFontSamplingDrawsTextAndFillsAsBilinearDoes) {
  // ImGui's default font at its own size, fills and rounded shapes: every sample of the atlas
  // lands on a texel centre, so nearest and bilinear filtering give the same pixels. Lines are
  // drawn as geometry (the baked line texture off) in both; from the baked texture they differ.
  Gl gl;
  auto frame = [&] {
    ImGui::NewFrame();
    auto l = gl.list();
    l->AddText({3, 3}, IM_COL32(255, 255, 255, 255), "Hello, 0.917");
    l->AddText({10.6f, 30.2f}, IM_COL32(255, 200, 0, 255), "x_t step 3/20");  // rounded down
    l->AddCircleFilled({80, 48}, 9.5f, IM_COL32(0, 200, 255, 200));
    l->AddRectFilled({4, 46}, {40, 60}, IM_COL32(90, 90, 90, 255), 4.0f);
    l->AddLine({50, 20}, {90, 60}, IM_COL32(255, 255, 255, 255), 1.0f);
    l->AddLine({50, 60}, {90, 24}, IM_COL32(255, 80, 80, 255), 2.0f);
    auto px = gl.draw({l.get()}, nullptr);
    ImGui::EndFrame();
    return px;
  };
  ASSERT_TRUE(ImGui::GetStyle().AntiAliasedLinesUseTex);  // ImGui's default
  const auto bakedBilinear = frame();
  ImGui::GetStyle().AntiAliasedLinesUseTex = false;
  const auto bilinear = frame();
  ASSERT_TRUE(imgui::gl3UseNearestFontSampling());
  EXPECT_FALSE(ImGui::GetStyle().AntiAliasedLinesUseTex);
  const auto nearest = frame();
  EXPECT_EQ(bilinear, nearest);
  ImGui::GetStyle().AntiAliasedLinesUseTex = true;
  EXPECT_NE(frame(), bakedBilinear);  // baked lines sampled nearest: not the same pixels
  size_t lit = 0;
  for (int y = 3; y < 16; ++y)
    for (int x = 3; x < 60; ++x) lit += pixel(nearest, x, y)[0] > 200;
  EXPECT_GT(lit, 40u);  // the text is there
}

}  // namespace
