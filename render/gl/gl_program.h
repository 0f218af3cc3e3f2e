#pragma once
/// @file
/// Shader compilation and linking for render/gl (internal; exposed so tests can feed it broken
/// sources). Needs a current OpenGL 3.3 core context.

namespace sluice::render::gl {

/// Compiles `vertex` as is and `fragment` after a "#version <fragmentVersion>" line (default
/// "330 core") and the shared sRGB encoder (shaders::kEncodeSrgb), links them and returns the
/// program. Throws sluice::Error
/// naming `name` with the GL info log if a stage fails to compile or the program to link.
/// The result is a GLuint (kept free of GL headers here so include order cannot drop the
/// prototypes GL_GLEXT_PROTOTYPES enables).
unsigned int linkProgram(const char* vertex, const char* fragment, const char* name,
                         const char* fragmentVersion = "330 core");

}  // namespace sluice::render::gl
