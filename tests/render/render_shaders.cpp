// Shader failures surface as sluice::Error carrying the GL info log, and the shipped shaders
// compile. Uses its own OSMesa core context, like the Renderer does.

#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "common/errors.h"
#include "render/gl/gl_program.h"
#include "render/gl/shaders.h"

namespace sluice::render {
namespace {

class ShaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const int attribs[] = {OSMESA_FORMAT,
                           OSMESA_RGBA,
                           OSMESA_PROFILE,
                           OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION,
                           3,
                           OSMESA_CONTEXT_MINOR_VERSION,
                           3,
                           0};
    mContext = OSMesaCreateContextAttribs(attribs, nullptr);
    ASSERT_NE(mContext, nullptr);
    ASSERT_TRUE(OSMesaMakeCurrent(mContext, mBuffer.data(), GL_UNSIGNED_BYTE, 4, 4));
  }
  void TearDown() override {
    OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);
    if (mContext != nullptr) OSMesaDestroyContext(mContext);
  }

  OSMesaContext mContext = nullptr;
  std::vector<GLubyte> mBuffer = std::vector<GLubyte>(4 * 4 * 4, 0);
};

std::string errorOf(const char* vertex, const char* fragment) {
  try {
    glDeleteProgram(gl::linkProgram(vertex, fragment, "broken"));
  } catch (const Error& e) {
    return e.what();
  }
  return "nothing thrown";
}

TEST_F(ShaderTest, ShippedProgramsCompileAndLink) {
  const std::string lit = shaders::litFragment();
  for (const auto& [vs, fs] : {std::pair{shaders::kSkyVertex, shaders::kSkyFragment},
                               {shaders::kLitVertex, lit.c_str()},
                               {shaders::kFlatVertex, shaders::kFlatFragment},
                               {shaders::kDiscVertex, shaders::kDiscFragment}}) {
    const GLuint program = gl::linkProgram(vs, fs, "shipped");
    EXPECT_NE(program, 0u);
    glDeleteProgram(program);
  }
}

TEST_F(ShaderTest, CompileErrorCarriesTheInfoLog) {
  // An undeclared identifier: Mesa's log names it, so the message must too.
  const std::string message = errorOf(
      shaders::kFlatVertex, "out vec4 fragColor;\nvoid main() { fragColor = undeclaredThing; }\n");
  EXPECT_NE(message.find("shader 'broken' failed to compile"), std::string::npos) << message;
  EXPECT_NE(message.find("undeclaredThing"), std::string::npos) << message;
}

TEST_F(ShaderTest, LinkErrorCarriesTheInfoLog) {
  // Both stages compile, but the varying vShared has different types in the two stages: a
  // link error whose log names the variable.
  const char* vertex =
      "#version 330 core\nout vec3 vShared;\n"
      "void main() { vShared = vec3(1.0); gl_Position = vec4(0.0); }\n";
  const std::string message = errorOf(
      vertex, "in vec4 vShared;\nout vec4 fragColor;\nvoid main() { fragColor = vShared; }\n");
  EXPECT_NE(message.find("program 'broken' failed to link"), std::string::npos) << message;
  EXPECT_NE(message.find("vShared"), std::string::npos) << message;
}

}  // namespace
}  // namespace sluice::render
