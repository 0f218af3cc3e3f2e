#include "render/gl/renderer.h"

#include "common/errors.h"

namespace sluice::render {
struct Renderer::Impl {};
Renderer::Renderer(int, int) { throw Error("renderer: not built yet"); }  // placeholder
Renderer::~Renderer() = default;
Image Renderer::renderMesh(const Mesh&, const View&) { return {}; }
Image Renderer::renderDiscs(const std::vector<Eigen::Vector3f>&, float, const View&) { return {}; }
std::string Renderer::rendererString() const { return {}; }
}  // namespace sluice::render
