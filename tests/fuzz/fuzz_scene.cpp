// libFuzzer target: scene JSON through the strict reader and the scene validator, and the
// same bytes as a --set assignment applied to the default scene. Nothing is rendered or read
// from disk (volume paths resolve under a directory that does not exist).
#include <cstddef>
#include <cstdint>
#include <string>

#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"
#include "parz/sweep/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto j = parz::parse_json(text, "fuzz.json");
    parz::sweep::parse_scene(j, "/nonexistent-parz-fuzz", "fuzz.json");
  } catch (const parz::InputError&) {}
  try {
    auto j = parz::sweep::default_scene_json();
    parz::sweep::apply_override(j, text);
    parz::sweep::parse_scene(j, "/nonexistent-parz-fuzz", "<built-in>");
  } catch (const parz::InputError&) {}
  return 0;
}
