#include "kernel_setup.hpp"

namespace parz::test {

sweep::Image KernelSetup::render(const std::vector<sweep::PixelRect>& rects) const {
  sweep::Image img = blank();
  for (const auto& r : rects) frame->render(r, img);
  return img;
}

std::unique_ptr<KernelSetup> make_kernel(nlohmann::json scene, const std::vector<std::string>& overrides,
                                         const std::string& base_dir) {
  for (const auto& o : overrides) sweep::apply_override(scene, o);
  auto k = std::make_unique<KernelSetup>();
  k->scene = sweep::parse_scene(scene, base_dir, "<test scene>");
  k->volume = sweep::load_volume(k->scene);
  k->tf = sweep::make_transfer_function(k->scene, k->volume);
  k->cls = std::make_unique<sweep::Classification>(k->volume, k->tf);
  const auto b = sweep::bounds(k->volume);
  k->camera = std::make_unique<sweep::Camera>(k->scene.camera, b[0], b[1], k->scene.width, k->scene.height);
  k->frame = std::make_unique<sweep::Frame>(*k->cls, *k->camera, k->scene.render);
  return k;
}

}  // namespace parz::test
