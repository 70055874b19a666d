// Builds the kernel's objects for a scene given as JSON (test-only convenience).
#pragma once
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "parz/sweep/kernel.hpp"
#include "parz/sweep/scene.hpp"

namespace parz::test {

/// A volume, its transfer function and its classification: what a scene's camera and render
/// settings do not change, so make_kernel shares it between set-ups of the same data.
struct Prepared {
  sweep::Volume volume;
  sweep::TransferFunction tf;
  std::unique_ptr<sweep::Classification> cls;
};

struct KernelSetup {
  sweep::Scene scene;
  std::shared_ptr<const Prepared> prepared;
  const sweep::Volume* volume = nullptr;       // prepared's
  const sweep::Classification* cls = nullptr;  // prepared's
  std::unique_ptr<sweep::Camera> camera;
  std::unique_ptr<sweep::Frame> frame;
  int width() const { return scene.width; }
  int height() const { return scene.height; }
  sweep::Image blank() const { return sweep::Image(scene.width, scene.height); }
  /// Render the given rects one after another into a fresh image.
  sweep::Image render(const std::vector<sweep::PixelRect>& rects) const;
  sweep::Image render_whole() const { return render({{0, 0, scene.width, scene.height}}); }
};

/// `base_dir` resolves relative volume paths; overrides are "key.path=value". The volume and
/// its classification are reused from the last few calls with the same volume and transfer
/// function (loading and classifying is most of a small test's time, 10-20x under sanitizers).
std::unique_ptr<KernelSetup> make_kernel(nlohmann::json scene, const std::vector<std::string>& overrides = {},
                                         const std::string& base_dir = ".");

}  // namespace parz::test
