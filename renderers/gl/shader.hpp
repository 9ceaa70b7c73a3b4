// GLSL program compile/link helper that turns GL's info log into a td::engine::Error.
#pragma once
#include <string>

#include "renderers/gl/gl_api.hpp"

namespace td::render::gl {

// Compiles and links a vertex + fragment program; `name` appears in the error message.
// Needs a current context. Throws td::engine::Error with the driver's log on failure.
GLuint buildProgram(const std::string& name, const std::string& vertexSource,
                    const std::string& fragmentSource);

// Throws td::engine::Error naming `where` if glGetError() reports an error.
void checkGlError(const std::string& where);

}  // namespace td::render::gl
