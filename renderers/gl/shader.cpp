// GLSL program compile/link helper.
#include "renderers/gl/shader.hpp"

#include <cstdio>
#include <vector>

#include "engine/core/error.hpp"

namespace td::render::gl {
namespace {

GLuint compile(const std::string& name, GLenum type, const std::string& src) {
  GLuint s = glCreateShader(type);
  const char* text = src.c_str();
  glShaderSource(s, 1, &text, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    GLint len = 0;
    glGetShaderiv(s, GL_INFO_LOG_LENGTH, &len);
    std::vector<char> log(static_cast<size_t>(len > 1 ? len : 1));
    glGetShaderInfoLog(s, len, nullptr, log.data());
    glDeleteShader(s);
    throw td::engine::Error("GLSL: " + name + (type == GL_VERTEX_SHADER ? " vertex" : " fragment") +
                            " shader does not compile: " + std::string(log.data()));
  }
  return s;
}

}  // namespace

GLuint buildProgram(const std::string& name, const std::string& vertexSource,
                    const std::string& fragmentSource) {
  GLuint vs = compile(name, GL_VERTEX_SHADER, vertexSource);
  GLuint fs = 0;
  try {
    fs = compile(name, GL_FRAGMENT_SHADER, fragmentSource);
  } catch (...) {
    glDeleteShader(vs);
    throw;
  }
  GLuint p = glCreateProgram();
  glAttachShader(p, vs);
  glAttachShader(p, fs);
  glLinkProgram(p);
  glDetachShader(p, vs);
  glDetachShader(p, fs);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    GLint len = 0;
    glGetProgramiv(p, GL_INFO_LOG_LENGTH, &len);
    std::vector<char> log(static_cast<size_t>(len > 1 ? len : 1));
    glGetProgramInfoLog(p, len, nullptr, log.data());
    glDeleteProgram(p);
    throw td::engine::Error("GLSL: " + name + " program does not link: " + std::string(log.data()));
  }
  return p;
}

void checkGlError(const std::string& where) {
  const GLenum e = glGetError();
  if (e != GL_NO_ERROR) {
    throw td::engine::Error("GL error 0x" + [e] {
      char buf[16];
      std::snprintf(buf, sizeof buf, "%04x", static_cast<unsigned>(e));
      return std::string(buf);
    }() + " in " + where);
  }
}

}  // namespace td::render::gl
