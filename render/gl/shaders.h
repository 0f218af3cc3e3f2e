#pragma once
/// @file
/// GLSL 3.30 core sources of the renderer's programs (internal to render/gl). Every program
/// shades in linear RGB and writes sRGB-encoded values to an RGBA8 target, so the bytes read
/// back are exactly what a PNG viewer should display.

namespace sluice::render::shaders {

/// IEC 61966-2-1 sRGB transfer function, shared by every fragment shader.
inline constexpr const char* kEncodeSrgb = R"(
vec3 encodeSrgb(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  vec3 lo = c * 12.92;
  vec3 hi = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;
  return mix(hi, lo, vec3(lessThanEqual(c, vec3(0.0031308))));
}
)";

/// Full-screen triangle from gl_VertexID; no attributes.
inline constexpr const char* kSkyVertex = R"(#version 330 core
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
)";

/// Vertical gradient by pixel row: gl_FragCoord.y is the pixel centre counted from the bottom,
/// so row r (top first) of an image h pixels tall gets t = (h - r - 0.5) / h.
inline constexpr const char* kSkyFragment = R"(
uniform vec3 uHorizon;
uniform vec3 uZenith;
uniform float uHeight;
out vec4 fragColor;
void main() {
  float t = gl_FragCoord.y / uHeight;
  fragColor = vec4(encodeSrgb(mix(uHorizon, uZenith, t)), 1.0);
}
)";

/// Positions and normals of the water mesh and the floor, in world coordinates.
inline constexpr const char* kLitVertex = R"(#version 330 core
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec3 aNormal;
uniform mat4 uViewProj;
out vec3 vWorld;
out vec3 vNormal;
void main() {
  vWorld = aPosition;
  vNormal = aNormal;
  gl_Position = uViewProj * vec4(aPosition, 1.0);
}
)";

/// Water (uMode 0): Lambert diffuse + Blinn-Phong specular (Blinn 1977) + Schlick's (1994)
/// approximation of the Fresnel reflectance with F0 = 0.02 (water, n = 1.33) reflecting the sky.
/// Floor (uMode 1): a box-filtered checker (analytic filtering, so the pattern does not shimmer
/// from frame to frame; MSAA does not anti-alias procedural textures) under the same light.
/// The shading normal is turned towards the eye: the mesh is drawn two-sided, so a surface whose
/// winding or normals are flipped still shades as seen from outside.
inline constexpr const char* kLitFragment = R"(
in vec3 vWorld;
in vec3 vNormal;
uniform int uMode;
uniform vec3 uEye;
uniform vec3 uToLight;
uniform vec3 uLightColor;
uniform vec3 uWater;
uniform vec3 uHorizon;
uniform vec3 uZenith;
uniform vec2 uCheckerOrigin;
uniform float uCheckerSize;
out vec4 fragColor;

vec3 sky(vec3 d) { return mix(uHorizon, uZenith, clamp(d.y, 0.0, 1.0)); }

float checker(vec2 p) {
  vec2 w = max(fwidth(p), vec2(1e-4));
  vec2 i = 2.0 * (abs(fract((p - 0.5 * w) * 0.5) - 0.5) - abs(fract((p + 0.5 * w) * 0.5) - 0.5)) / w;
  return 0.5 - 0.5 * i.x * i.y;
}

void main() {
  vec3 V = normalize(uEye - vWorld);
  vec3 N = normalize(vNormal);
  if (dot(N, V) < 0.0) N = -N;
  float nDotL = max(dot(N, uToLight), 0.0);
  vec3 ambient = 0.25 * mix(uHorizon, uZenith, 0.5);
  vec3 color;
  if (uMode == 0) {
    vec3 H = normalize(uToLight + V);
    float specular = nDotL > 0.0 ? pow(max(dot(N, H), 0.0), 96.0) : 0.0;
    float cosV = clamp(dot(N, V), 0.0, 1.0);
    float fresnel = 0.02 + 0.98 * pow(1.0 - cosV, 5.0);
    vec3 body = uWater * (ambient + 0.8 * uLightColor * nDotL);
    color = mix(body, sky(reflect(-V, N)), fresnel) + 0.6 * specular * uLightColor;
  } else {
    float k = checker((vWorld.xz - uCheckerOrigin) / uCheckerSize);
    vec3 albedo = mix(vec3(0.44, 0.43, 0.41), vec3(0.34, 0.34, 0.33), k);
    color = albedo * (ambient + uLightColor * nDotL);
  }
  fragColor = vec4(encodeSrgb(color), 1.0);
}
)";

/// Unlit geometry of one colour: wall edges, translucent walls, the 2D container.
inline constexpr const char* kFlatVertex = R"(#version 330 core
layout(location = 0) in vec3 aPosition;
uniform mat4 uViewProj;
void main() { gl_Position = uViewProj * vec4(aPosition, 1.0); }
)";

inline constexpr const char* kFlatFragment = R"(
uniform vec4 uColor;
out vec4 fragColor;
void main() { fragColor = vec4(encodeSrgb(uColor.rgb), uColor.a); }
)";

/// One instanced quad per particle in the plane z = centre.z; the fragment shader cuts the disc
/// out with a one-pixel coverage ramp (alpha) so edges are smooth without per-sample shading.
inline constexpr const char* kDiscVertex = R"(#version 330 core
layout(location = 0) in vec2 aCorner;
layout(location = 1) in vec3 aCentre;
uniform mat4 uViewProj;
uniform float uRadius;
out vec2 vCorner;
out float vWorldY;
void main() {
  vCorner = aCorner;
  vWorldY = aCentre.y;
  gl_Position = uViewProj * vec4(aCentre + vec3(aCorner * uRadius, 0.0), 1.0);
}
)";

/// Water colour darkened with depth: factor 0.7 at the container floor to 1.0 at its top, a
/// cue for the pressure gradient that flat discs would otherwise hide.
inline constexpr const char* kDiscFragment = R"(
in vec2 vCorner;
in float vWorldY;
uniform vec3 uWater;
uniform float uFloorY;
uniform float uTopY;
out vec4 fragColor;
void main() {
  float d = length(vCorner);
  float coverage = clamp((1.0 - d) / max(fwidth(d), 1e-6) + 0.5, 0.0, 1.0);
  if (coverage <= 0.0) discard;
  float h = clamp((vWorldY - uFloorY) / max(uTopY - uFloorY, 1e-6), 0.0, 1.0);
  fragColor = vec4(encodeSrgb(uWater * mix(0.7, 1.0, h)), coverage);
}
)";

}  // namespace sluice::render::shaders
