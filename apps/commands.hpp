// The study commands (profile, simulate, report), one function each; main.cpp parses the
// command line and calls them. Each returns the process exit code and throws the library's
// exceptions, which main turns into one line and an exit code.
#pragma once
#include <string>
#include <vector>

#include "parz/scheduling/rect.hpp"

namespace parz::app {

struct ProfileArgs {
  std::string scene, out;
  std::vector<std::string> sets;
  std::vector<int> sizes;  ///< calibration tile sides (empty: the library's default)
  int repeat = 2;
  bool validate = false;
};
int cmd_profile(const ProfileArgs& a);

}  // namespace parz::app
