#include "kernel_setup.hpp"

#include <deque>
#include <mutex>

namespace parz::test {

sweep::Image KernelSetup::render(const std::vector<sweep::PixelRect>& rects) const {
  sweep::Image img = blank();
  for (const auto& r : rects) frame->render(r, img);
  return img;
}

namespace {

std::shared_ptr<const Prepared> prepared_for(const sweep::Scene& parsed, const nlohmann::json& scene,
                                             const std::string& base_dir) {
  static std::mutex mu;
  static std::deque<std::pair<std::string, std::shared_ptr<const Prepared>>> cache;  // newest first
  const std::string key = base_dir + "\n" + scene.value("volume", nlohmann::json()).dump() + "\n" +
                          scene.value("transfer_function", nlohmann::json()).dump();
  std::lock_guard<std::mutex> lock(mu);
  for (const auto& [k, p] : cache)
    if (k == key) return p;
  auto p = std::make_shared<Prepared>();
  p->volume = sweep::load_volume(parsed);
  p->tf = sweep::make_transfer_function(parsed, p->volume);
  p->cls = std::make_unique<sweep::Classification>(p->volume, p->tf);
  cache.emplace_front(key, p);
  if (cache.size() > 2) cache.pop_back();  // two volumes at most: the real ones are large
  return p;
}

}  // namespace

std::unique_ptr<KernelSetup> make_kernel(nlohmann::json scene, const std::vector<std::string>& overrides,
                                         const std::string& base_dir) {
  for (const auto& o : overrides) sweep::apply_override(scene, o);
  auto k = std::make_unique<KernelSetup>();
  k->scene = sweep::parse_scene(scene, base_dir, "<test scene>");
  k->prepared = prepared_for(k->scene, scene, base_dir);
  k->volume = &k->prepared->volume;
  k->cls = k->prepared->cls.get();
  const auto b = sweep::bounds(*k->volume);
  k->camera = std::make_unique<sweep::Camera>(k->scene.camera, b[0], b[1], k->scene.width, k->scene.height);
  k->frame = std::make_unique<sweep::Frame>(*k->cls, *k->camera, k->scene.render);
  return k;
}

}  // namespace parz::test
