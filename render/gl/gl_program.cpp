// Core entry points are exported by libOSMesa (see renderer.cpp); prototypes before any GL
// header.
#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>

#include "render/gl/gl_program.h"

#include <algorithm>
#include <string>

#include "common/errors.h"
#include "render/gl/shaders.h"

namespace sluice::render::gl {

namespace {

GLuint compileShader(GLenum type, const std::string& source, const char* name) {
  const GLuint shader = glCreateShader(type);
  const char* text = source.c_str();
  glShaderSource(shader, 1, &text, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    GLint length = 0;
    glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
    glGetShaderInfoLog(shader, length, nullptr, log.data());
    glDeleteShader(shader);
    throw Error(std::string("renderer: shader '") + name + "' failed to compile: " + log.c_str());
  }
  return shader;
}

}  // namespace

GLuint linkProgram(const char* vertex, const char* fragment, const char* name,
                   const char* fragmentVersion) {
  const GLuint vs = compileShader(GL_VERTEX_SHADER, vertex, name);
  const std::string fs_source =
      std::string("#version ") + fragmentVersion + "\n" + shaders::kEncodeSrgb + fragment;
  GLuint fs = 0;
  try {
    fs = compileShader(GL_FRAGMENT_SHADER, fs_source, name);
  } catch (...) {
    glDeleteShader(vs);
    throw;
  }
  const GLuint program = glCreateProgram();
  glAttachShader(program, vs);
  glAttachShader(program, fs);
  glLinkProgram(program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = GL_FALSE;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    GLint length = 0;
    glGetProgramiv(program, GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
    glGetProgramInfoLog(program, length, nullptr, log.data());
    glDeleteProgram(program);
    throw Error(std::string("renderer: program '") + name + "' failed to link: " + log.c_str());
  }
  return program;
}

}  // namespace sluice::render::gl
