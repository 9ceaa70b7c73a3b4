// GL types, enums and run-time loaded entry points (glad style): include this instead of any GL
// header.
#pragma once
// GL/glcorearb.h holds only core-profile types and enums; we never let it declare prototypes, and
// every gl* name below is a macro for our own function pointer, so one binary can drive an OSMesa
// context and a GLFW window (whose libGL dispatch is a different library). Never include GL/gl.h,
// GL/osmesa.h or a GLFW header without GLFW_INCLUDE_NONE in the same file as this header.
#include <GL/glcorearb.h>

#include "renderers/gl/gl_loader.hpp"

#define TD_GL_REQUIRED(type, name) extern type tdgl_##name;
#define TD_GL_OPTIONAL(type, name) extern type tdgl_##name;
#include "renderers/gl/gl_functions.inc"
#undef TD_GL_REQUIRED
#undef TD_GL_OPTIONAL

#define glActiveTexture tdgl_glActiveTexture
#define glAttachShader tdgl_glAttachShader
#define glBindAttribLocation tdgl_glBindAttribLocation
#define glBindBuffer tdgl_glBindBuffer
#define glBindFramebuffer tdgl_glBindFramebuffer
#define glBindRenderbuffer tdgl_glBindRenderbuffer
#define glBindSampler tdgl_glBindSampler
#define glBindTexture tdgl_glBindTexture
#define glBindVertexArray tdgl_glBindVertexArray
#define glBlendEquation tdgl_glBlendEquation
#define glBlendEquationSeparate tdgl_glBlendEquationSeparate
#define glBlendFunc tdgl_glBlendFunc
#define glBlendFuncSeparate tdgl_glBlendFuncSeparate
#define glBlitFramebuffer tdgl_glBlitFramebuffer
#define glBufferData tdgl_glBufferData
#define glBufferSubData tdgl_glBufferSubData
#define glCheckFramebufferStatus tdgl_glCheckFramebufferStatus
#define glClear tdgl_glClear
#define glClearBufferfv tdgl_glClearBufferfv
#define glClearColor tdgl_glClearColor
#define glClearDepth tdgl_glClearDepth
#define glClipControl tdgl_glClipControl
#define glCompileShader tdgl_glCompileShader
#define glCreateProgram tdgl_glCreateProgram
#define glCreateShader tdgl_glCreateShader
#define glCullFace tdgl_glCullFace
#define glDeleteBuffers tdgl_glDeleteBuffers
#define glDeleteFramebuffers tdgl_glDeleteFramebuffers
#define glDeleteProgram tdgl_glDeleteProgram
#define glDeleteRenderbuffers tdgl_glDeleteRenderbuffers
#define glDeleteShader tdgl_glDeleteShader
#define glDeleteTextures tdgl_glDeleteTextures
#define glDeleteVertexArrays tdgl_glDeleteVertexArrays
#define glDepthFunc tdgl_glDepthFunc
#define glDepthMask tdgl_glDepthMask
#define glDetachShader tdgl_glDetachShader
#define glDisable tdgl_glDisable
#define glDisableVertexAttribArray tdgl_glDisableVertexAttribArray
#define glDrawArrays tdgl_glDrawArrays
#define glDrawArraysInstanced tdgl_glDrawArraysInstanced
#define glDrawBuffer tdgl_glDrawBuffer
#define glDrawBuffers tdgl_glDrawBuffers
#define glDrawElements tdgl_glDrawElements
#define glDrawElementsBaseVertex tdgl_glDrawElementsBaseVertex
#define glDrawElementsInstanced tdgl_glDrawElementsInstanced
#define glEnable tdgl_glEnable
#define glEnableVertexAttribArray tdgl_glEnableVertexAttribArray
#define glFinish tdgl_glFinish
#define glFlush tdgl_glFlush
#define glFramebufferRenderbuffer tdgl_glFramebufferRenderbuffer
#define glFramebufferTexture2D tdgl_glFramebufferTexture2D
#define glFrontFace tdgl_glFrontFace
#define glGenBuffers tdgl_glGenBuffers
#define glGenFramebuffers tdgl_glGenFramebuffers
#define glGenRenderbuffers tdgl_glGenRenderbuffers
#define glGenTextures tdgl_glGenTextures
#define glGenVertexArrays tdgl_glGenVertexArrays
#define glGetAttribLocation tdgl_glGetAttribLocation
#define glGetError tdgl_glGetError
#define glGetFloatv tdgl_glGetFloatv
#define glGetIntegerv tdgl_glGetIntegerv
#define glGetProgramInfoLog tdgl_glGetProgramInfoLog
#define glGetProgramiv tdgl_glGetProgramiv
#define glGetShaderInfoLog tdgl_glGetShaderInfoLog
#define glGetShaderiv tdgl_glGetShaderiv
#define glGetString tdgl_glGetString
#define glGetStringi tdgl_glGetStringi
#define glGetUniformLocation tdgl_glGetUniformLocation
#define glIsEnabled tdgl_glIsEnabled
#define glIsProgram tdgl_glIsProgram
#define glLineWidth tdgl_glLineWidth
#define glLinkProgram tdgl_glLinkProgram
#define glPixelStorei tdgl_glPixelStorei
#define glPolygonMode tdgl_glPolygonMode
#define glPolygonOffset tdgl_glPolygonOffset
#define glReadBuffer tdgl_glReadBuffer
#define glReadPixels tdgl_glReadPixels
#define glRenderbufferStorage tdgl_glRenderbufferStorage
#define glScissor tdgl_glScissor
#define glShaderSource tdgl_glShaderSource
#define glTexImage2D tdgl_glTexImage2D
#define glTexParameteri tdgl_glTexParameteri
#define glTexSubImage2D tdgl_glTexSubImage2D
#define glUniform1f tdgl_glUniform1f
#define glUniform1i tdgl_glUniform1i
#define glUniform2f tdgl_glUniform2f
#define glUniform3f tdgl_glUniform3f
#define glUniform3fv tdgl_glUniform3fv
#define glUniform4f tdgl_glUniform4f
#define glUniformMatrix3fv tdgl_glUniformMatrix3fv
#define glUniformMatrix4fv tdgl_glUniformMatrix4fv
#define glUseProgram tdgl_glUseProgram
#define glVertexAttribDivisor tdgl_glVertexAttribDivisor
#define glVertexAttribPointer tdgl_glVertexAttribPointer
#define glViewport tdgl_glViewport
