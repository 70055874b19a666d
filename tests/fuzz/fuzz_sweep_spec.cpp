// libFuzzer target: a sweep spec through the strict reader and parse_sweep_spec (every key,
// the policy grids, the run count, excludes, duplicates), and the same bytes as results.jsonl
// text through the resume reader. The spec's scenes resolve under a directory that holds one
// scene file, scene.json, so the fuzzer reaches past the scenes list.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"
#include "sweep.hpp"

namespace {
const std::filesystem::path& scene_dir() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d =
        std::filesystem::temp_directory_path() / ("parz-fuzz-sweep-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    std::ofstream(d / "scene.json") << "{}\n";
    return d;
  }();
  return dir;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto j = parz::parse_json(text, "spec.json");
    (void)parz::app::parse_sweep_spec(j, scene_dir());
  } catch (const parz::InputError&) {}
  try {
    std::size_t end = 0;
    (void)parz::app::parse_results(text, "results.jsonl", end);
  } catch (const parz::InputError&) {}
  return 0;
}
