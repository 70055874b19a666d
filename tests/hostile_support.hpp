// What the hostile-input tests (test_hostile.cpp, test_hostile_study.cpp) share: the program
// run in a scratch directory, a small generated scene, shell quoting, what a run left behind,
// and the check that an error is one readable line. Test-only; the target that includes it
// defines PARZ_CLI_PATH.
#pragma once
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "support/support.hpp"

namespace parz::test::hostile {

inline Run cli(const std::string& args, const std::filesystem::path& dir, const std::string& prefix = "") {
  return run_program(PARZ_CLI_PATH, args, dir, prefix);
}

inline nlohmann::json small_scene() {
  return {{"volume", {{"generator", "marschner-lobb"}, {"size", {16, 16, 16}}}},
          {"transfer_function", {{"preset", "threshold"}, {"threshold", 0.3}, {"max_opacity", 0.6}}},
          {"camera", {{"azimuth", 30}, {"elevation", 20}}},
          {"image", {{"width", 32}, {"height", 24}}}};
}

/// `p` as one shell word (the scratch paths hold no single quote).
inline std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

/// Names in `dir` other than the ones listed (the inputs a test wrote).
inline std::vector<std::string> leftovers(const std::filesystem::path& dir, const std::vector<std::string>& inputs) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (std::find(inputs.begin(), inputs.end(), n) == inputs.end()) out.push_back(n);
  }
  return out;
}

/// One error line on stderr, of a readable length (after the warning lines before it: the
/// tests' environment accepts a cost model's error, which simulate says in a line of its own).
inline void check_one_line(const Run& r) {
  INFO(r.err);
  std::string err = r.err;
  while (err.rfind("parzsweep: warning: ", 0) == 0 && err.find('\n') != std::string::npos)
    err.erase(0, err.find('\n') + 1);
  CHECK(err.size() < 2000);
  CHECK(err.find('\n') == err.size() - 1);
}

}  // namespace parz::test::hostile
