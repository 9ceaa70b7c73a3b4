// Shared helpers for GL tests: a minimal coloured-triangle program and pixel access.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "renderers/gl/gl_api.hpp"
#include "renderers/gl/shader.hpp"

namespace td::render::test {

// Draws one triangle (NDC coordinates) in solid `rgb` into the currently bound framebuffer.
inline void drawTriangle(const std::array<float, 6>& ndc, const std::array<float, 3>& rgb) {
  const char* vs = R"(#version 330 core
layout(location = 0) in vec2 aPos;
void main() { gl_Position = vec4(aPos, 0.0, 1.0); })";
  const char* fs = R"(#version 330 core
uniform vec3 uColor;
out vec4 outColor;
void main() { outColor = vec4(uColor, 1.0); })";
  GLuint prog = gl::buildProgram("test triangle", vs, fs);
  GLuint vao = 0, vbo = 0;
  glGenVertexArrays(1, &vao);
  glBindVertexArray(vao);
  glGenBuffers(1, &vbo);
  glBindBuffer(GL_ARRAY_BUFFER, vbo);
  glBufferData(GL_ARRAY_BUFFER, sizeof(float) * 6, ndc.data(), GL_STATIC_DRAW);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 2 * sizeof(float), nullptr);
  glEnableVertexAttribArray(0);
  glUseProgram(prog);
  glUniform3f(glGetUniformLocation(prog, "uColor"), rgb[0], rgb[1], rgb[2]);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glFinish();
  glDeleteBuffers(1, &vbo);
  glDeleteVertexArrays(1, &vao);
  glDeleteProgram(prog);
}

inline std::array<int, 4> pixel(const std::vector<uint8_t>& rgba, int width, int x, int y) {
  const size_t i = (static_cast<size_t>(y) * width + x) * 4;
  return {rgba[i], rgba[i + 1], rgba[i + 2], rgba[i + 3]};
}

}  // namespace td::render::test
