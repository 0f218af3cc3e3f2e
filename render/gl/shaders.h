#pragma once
/// @file
/// GLSL 3.30 core sources of the renderer's programs (internal to render/gl). Every program
/// shades in linear RGB and writes sRGB-encoded values to an RGBA8 target, so the bytes read
/// back are exactly what a PNG viewer should display.

#include <string>

namespace sluice::render::shaders {

/// IEC 61966-2-1 sRGB transfer function, shared by every fragment shader.
inline constexpr const char* kEncodeSrgb = R"(
vec3 encodeSrgb(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  vec3 lo = c * 12.92;
  vec3 hi = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;
  return mix(hi, lo, vec3(lessThanEqual(c, vec3(0.0031308))));
}
vec3 decodeSrgb(vec3 c) {
  vec3 lo = c / 12.92;
  vec3 hi = pow((c + 0.055) / 1.055, vec3(2.4));
  return mix(hi, lo, vec3(lessThanEqual(c, vec3(0.04045))));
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

/// Uniforms and functions shared by the forward lit program and the deferred water resolve
/// (litFragment(), waterResolveFragment()).
inline constexpr const char* kLitCommon = R"(
uniform vec3 uEye;
uniform vec3 uToLight;
uniform vec3 uLightColor;
uniform vec3 uWater;
uniform vec3 uAlbedo;
uniform vec3 uHorizon;
uniform vec3 uZenith;
uniform vec2 uCheckerOrigin;
uniform float uCheckerSize;
uniform int uShadows;
uniform int uPcf;
uniform float uShadowTexel;
uniform float uNormalBias;
uniform mat4 uLightViewProj;
uniform sampler2DShadow uShadowMap;
uniform sampler2D uWaterShadowMap;
uniform float uLightDepthRange;
uniform int uAbsorb;
uniform vec3 uSigma;
uniform float uRefraction;
uniform vec2 uViewport;
uniform float uNear;
uniform float uFar;
uniform mat4 uView;
uniform float uF0;
uniform float uSpecular;
uniform float uShininess;
uniform sampler2D uBackground;

vec3 sky(vec3 d) { return mix(uHorizon, uZenith, clamp(d.y, 0.0, 1.0)); }

float checker(vec2 p) {
  vec2 w = max(fwidth(p), vec2(1e-4));
  vec2 i = 2.0 * (abs(fract((p - 0.5 * w) * 0.5) - 0.5) - abs(fract((p + 0.5 * w) * 0.5) - 0.5)) / w;
  return 0.5 - 0.5 * i.x * i.y;
}

vec3 lightVisibility(vec3 world, vec3 n) {
  if (uShadows == 0) return vec3(1.0);
  // Offset along the normal facing the light: removes acne on surfaces lit at grazing angles.
  vec3 nl = dot(n, uToLight) < 0.0 ? -n : n;
  vec4 lc = uLightViewProj * vec4(world + nl * uNormalBias, 1.0);
  vec3 p = lc.xyz / lc.w * 0.5 + 0.5;
  if (p.x < 0.0 || p.y < 0.0 || p.x > 1.0 || p.y > 1.0 || p.z > 1.0) return vec3(1.0);
  float solid = 0.0;
  vec3 water = vec3(0.0);
  float taps = 0.0;
  for (int dy = -uPcf; dy <= uPcf; ++dy) {
    for (int dx = -uPcf; dx <= uPcf; ++dx) {
      vec2 uv = p.xy + vec2(dx, dy) * uShadowTexel;
      solid += texture(uShadowMap, vec3(uv, p.z));
      // Water is not opaque: the light reaching a point has crossed the water between the
      // first and the last water surface the light meets before the point, and keeps
      // exp(-sigma L) of it (orthographic light: depth is linear over uLightDepthRange metres;
      // the gaps of a water body folded over itself count as water).
      vec2 span = texture(uWaterShadowMap, uv).rg;  // (last, 1 - first) water depth
      float path = max(min(p.z, span.r) - (1.0 - span.g), 0.0) * uLightDepthRange;
      water += exp(-uSigma * path);
      taps += 1.0;
    }
  }
  return (solid / taps) * (water / taps);
}

float linearDepth(float d) {
  float z = 2.0 * d - 1.0;
  return 2.0 * uNear * uFar / (uFar + uNear - z * (uFar - uNear));
}

// Linear colour of a lit surface: water (mode 0), floor (1) or solid (2) at `world` with the
// interpolated `normal`, window depth `fragDepth` at window position `fragXY`; `backDepth` is
// the farthest water surface's window depth there (read only for water with uAbsorb == 1).
vec3 shade(int mode, vec3 world, vec3 normal, float fragDepth, float backDepth, vec2 fragXY) {
  vec3 V = normalize(uEye - world);
  vec3 N = normalize(normal);
  if (dot(N, V) < 0.0) N = -N;
  float nDotL = max(dot(N, uToLight), 0.0);
  vec3 ambient = 0.25 * mix(uHorizon, uZenith, 0.5);
  vec3 visible = nDotL > 0.0 ? lightVisibility(world, N) : vec3(0.0);
  vec3 color;
  if (mode == 0) {
    vec3 H = normalize(uToLight + V);
    float specular = nDotL > 0.0 ? pow(max(dot(N, H), 0.0), uShininess) : 0.0;
    float cosV = clamp(dot(N, V), 0.0, 1.0);
    float fresnel = uF0 + (1.0 - uF0) * pow(1.0 - cosV, 5.0);
    vec3 body = uWater * (ambient + 0.8 * uLightColor * nDotL * visible);
    vec3 transmitted = body;
    if (uAbsorb == 1) {
      float front = linearDepth(fragDepth);
      float back = linearDepth(backDepth);
      float thickness = max(back - front, 0.0);
      vec3 nView = mat3(uView) * N;
      vec2 uv = fragXY / uViewport -
                uRefraction * nView.xy * vec2(uViewport.y / uViewport.x, 1.0);
      vec3 background = decodeSrgb(texture(uBackground, clamp(uv, vec2(0.0), vec2(1.0))).rgb);
      vec3 T = exp(-uSigma * thickness);
      transmitted = background * T + body * (vec3(1.0) - T);
    }
    color = mix(transmitted, sky(reflect(-V, N)), fresnel) +
            uSpecular * specular * visible * uLightColor;
  } else {
    vec3 albedo = uAlbedo;
    if (mode == 1) {
      float k = checker((world.xz - uCheckerOrigin) / uCheckerSize);
      albedo = mix(vec3(0.44, 0.43, 0.41), vec3(0.34, 0.34, 0.33), k);
    }
    color = albedo * (ambient + uLightColor * nDotL * visible);
  }
  return color;
}
)";

/// Water (uMode 0), floor (uMode 1: a box-filtered checker, analytic filtering so the pattern
/// does not shimmer; MSAA does not anti-alias procedural textures) and solids (uMode 2: walls,
/// obstacles, of uAlbedo), all lit by one directional light whose shadow map is sampled with
/// percentage-closer filtering (Reeves et al. 1987): (2 uPcf + 1)^2 taps of the hardware's
/// bilinear depth comparison for the opaque casters (obstacles), and the same taps of a second
/// map holding the water's first surface seen from the light, through which the light is
/// attenuated by Beer-Lambert absorption (coloured, soft shadows of water; no caustics).
/// Water: Schlick's (1994) Fresnel reflectance, F0 from the index of refraction, reflecting the
/// sky environment; the transmitted part is the background (sky, floor, walls; rendered before
/// the water into uBackground) looked up displaced by the view-space normal (screen-space
/// refraction) and attenuated by Beer-Lambert absorption exp(-sigma d) over the water thickness d
/// between this (nearest) surface and the farthest water surface behind the pixel (uBackDepth),
/// the rest filled by the lit water colour (in-scattering); plus a Blinn-Phong (1977)
/// highlight. The shading normal is turned towards the eye: the mesh is drawn two-sided, so a
/// surface whose winding or normals are flipped still shades as seen from outside.
inline constexpr const char* kLitMain = R"(
in vec3 vWorld;
in vec3 vNormal;
uniform int uMode;
uniform sampler2D uBackDepth;
out vec4 fragColor;

void main() {
  float back = 0.0;
  if (uMode == 0 && uAbsorb == 1) back = texelFetch(uBackDepth, ivec2(gl_FragCoord.xy), 0).r;
  fragColor = vec4(encodeSrgb(shade(uMode, vWorld, vNormal, gl_FragCoord.z, back,
                                    gl_FragCoord.xy)), 1.0);
}
)";

/// Deferred water, first half (GLSL 4.30: image atomics): the nearest water surface's world
/// position and window depth, and its interpolated normal, into two RGBA32F targets under the
/// ordinary depth test (which also sets the stencil); and, for every water fragment whether it
/// passes the test or not (no early fragment tests are declared, so the shader runs before the
/// test), the largest window depth per pixel by an atomic maximum on the depth's bits (non-negative
/// floats order like their bit patterns): the farthest water surface, the absorption thickness pass
/// folded into this one.
inline constexpr const char* kWaterGbufferFragment = R"(
in vec3 vWorld;
in vec3 vNormal;
layout(binding = 0, r32ui) uniform uimage2D uFarDepth;
layout(location = 0) out vec4 gPosition;
layout(location = 1) out vec4 gNormal;
void main() {
  imageAtomicMax(uFarDepth, ivec2(gl_FragCoord.xy), floatBitsToUint(gl_FragCoord.z));
  gPosition = vec4(vWorld, gl_FragCoord.z);
  gNormal = vec4(vNormal, 1.0);
}
)";

/// Deferred water, second half: one full-screen pass, stencil-tested to the water pixels,
/// shades each once with the forward program's shade() on the stored position, normal and
/// depths (the same inputs the forward pass interpolates, so the same colour).
/// On llvmpipe this is the point: a forward pass shades a whole 4x4 block for every tiny
/// triangle touching it, about one triangle per pixel for a 1M-triangle mesh at 1280x720.
inline constexpr const char* kWaterResolveMain = R"(
uniform sampler2D uGPosition;
uniform sampler2D uGNormal;
uniform usampler2D uFarDepth;
out vec4 fragColor;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec4 n = texelFetch(uGNormal, p, 0);
  vec4 w = texelFetch(uGPosition, p, 0);
  float back = uintBitsToFloat(texelFetch(uFarDepth, p, 0).r);
  fragColor = vec4(encodeSrgb(shade(0, w.xyz, n.xyz, w.w, back, gl_FragCoord.xy)), 1.0);
}
)";

/// The lit program's fragment source (kLitCommon + kLitMain).
inline std::string litFragment() {
  return std::string(kLitCommon) + kLitMain;
}

/// The deferred water resolve's fragment source (kLitCommon + kWaterResolveMain).
inline std::string waterResolveFragment() {
  return std::string(kLitCommon) + kWaterResolveMain;
}

/// Depth only (the shadow map and the water's far-surface depth).
inline constexpr const char* kDepthVertex = R"(#version 330 core
layout(location = 0) in vec3 aPosition;
uniform mat4 uViewProj;
void main() { gl_Position = uViewProj * vec4(aPosition, 1.0); }
)";

inline constexpr const char* kDepthFragment = R"(
void main() {}
)";

/// The water's depth span from the light in one pass without a depth test: blended with
/// GL_MAX into an RG32F target cleared to 0, red keeps the largest depth (last surface) and
/// green the largest 1 - depth (first surface).
inline constexpr const char* kDepthSpanFragment = R"(
out vec4 fragColor;
void main() { fragColor = vec4(gl_FragCoord.z, 1.0 - gl_FragCoord.z, 0.0, 1.0); }
)";

/// Particle view: one point sprite per particle, sized to the projected sphere diameter.
inline constexpr const char* kParticleVertex = R"(#version 330 core
layout(location = 0) in vec3 aCentre;
layout(location = 1) in vec3 aColor;
uniform mat4 uView;
uniform mat4 uProj;
uniform float uRadius;
uniform float uViewportHeight;
out vec3 vColor;
out vec3 vCentreView;
void main() {
  vec4 c = uView * vec4(aCentre, 1.0);
  vCentreView = c.xyz;
  vColor = aColor;
  gl_Position = uProj * c;
  gl_PointSize = max(uProj[1][1] * uRadius / gl_Position.w * uViewportHeight, 1.0);
}
)";

/// Spheres (uSpheres 1): a ray-cast impostor: the sprite's point coordinate gives the view-space
/// normal of the sphere, the exact depth of that point is written, and the colour-map colour
/// (linear, aColor) is lit by the light (Lambert + a small Blinn-Phong highlight). Discs
/// (uSpheres 0): flat colour with a one-pixel coverage ramp at the rim, alpha blended.
inline constexpr const char* kParticleFragment = R"(
in vec3 vColor;
in vec3 vCentreView;
uniform int uSpheres;
uniform float uRadius;
uniform mat4 uProj;
uniform vec3 uToLightView;
uniform vec3 uLightColor;
uniform vec3 uAmbient;
out vec4 fragColor;
void main() {
  vec2 c = gl_PointCoord * 2.0 - 1.0;
  c.y = -c.y;
  float d2 = dot(c, c);
  if (uSpheres == 0) {
    float d = sqrt(d2);
    float coverage = clamp((1.0 - d) / max(fwidth(d), 1e-6) + 0.5, 0.0, 1.0);
    if (coverage <= 0.0) discard;
    fragColor = vec4(encodeSrgb(vColor), coverage);
    gl_FragDepth = gl_FragCoord.z;
    return;
  }
  if (d2 > 1.0) discard;
  vec3 n = vec3(c, sqrt(1.0 - d2));
  vec4 clip = uProj * vec4(vCentreView + uRadius * n, 1.0);
  gl_FragDepth = clip.z / clip.w * 0.5 + 0.5;
  float nDotL = max(dot(n, uToLightView), 0.0);
  vec3 h = normalize(uToLightView + vec3(0.0, 0.0, 1.0));
  float specular = nDotL > 0.0 ? pow(max(dot(n, h), 0.0), 48.0) : 0.0;
  vec3 color = vColor * (uAmbient + 0.85 * uLightColor * nDotL) + 0.25 * specular * uLightColor;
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
