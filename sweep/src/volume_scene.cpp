// A scene for a bare volume (`parzsweep render VOLUME`, `parzsweep scene VOLUME`): the shared
// scenes' camera and image with a threshold transfer function at Otsu's threshold of the
// volume's histogram (the value that best separates its samples into two classes: for CT and
// MRI, air from tissue).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "parz/sweep/scene.hpp"
#include "parz/sweep/volume_io.hpp"

namespace parz::sweep {
namespace fs = std::filesystem;
using json = nlohmann::json;

bool is_volume_path(const fs::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".gz") return path.stem().extension() == ".nii";
  for (const char* e : {".nrrd", ".nhdr", ".mhd", ".mha", ".vti", ".nii", ".hdr", ".raw"})
    if (ext == e) return true;
  return false;
}

double otsu_threshold(const Volume& v, int bins) {
  const double lo = v.value_min, hi = v.value_max;
  if (!(hi > lo) || bins < 2) return lo;
  // an integer-valued volume of fewer distinct values than bins gets one bin per value
  const bool integral = v.type != VoxelType::float32 && hi - lo + 1 <= bins;
  const int n = integral ? static_cast<int>(hi - lo) + 1 : bins;
  const double width = integral ? 1.0 : (hi - lo) / n;
  std::vector<double> count(static_cast<std::size_t>(n), 0.0);
  for (float s : v.samples) {
    if (!std::isfinite(s)) continue;
    const int b = std::min(n - 1, static_cast<int>((s - lo) / width + (integral ? 0.5 : 0.0)));
    count[static_cast<std::size_t>(std::max(0, b))] += 1;
  }
  auto centre = [&](int b) { return integral ? lo + b : lo + (b + 0.5) * width; };
  double total = 0, sum = 0;
  for (int b = 0; b < n; ++b)
    total += count[static_cast<std::size_t>(b)], sum += count[static_cast<std::size_t>(b)] * centre(b);
  // the split after bin b maximising the between-class variance w0 w1 (m0 - m1)^2
  // (empty bins between two classes give a run of equal maxima: take the middle of the run)
  std::vector<double> between(static_cast<std::size_t>(n), -1.0);
  double w0 = 0, sum0 = 0, best = -1;
  for (int b = 0; b + 1 < n; ++b) {
    w0 += count[static_cast<std::size_t>(b)];
    sum0 += count[static_cast<std::size_t>(b)] * centre(b);
    const double w1 = total - w0;
    if (w0 == 0 || w1 == 0) continue;
    const double d = sum0 / w0 - (sum - sum0) / w1;
    between[static_cast<std::size_t>(b)] = w0 * w1 * d * d;
    best = std::max(best, between[static_cast<std::size_t>(b)]);
  }
  if (best < 0) return lo;  // one class only
  int first = -1, last = -1;
  for (int b = 0; b + 1 < n; ++b)
    if (between[static_cast<std::size_t>(b)] >= best * (1 - 1e-12)) {
      if (first < 0) first = b;
      last = b;
    } else if (first >= 0) {
      break;
    }
  // the threshold between the classes: the upper edge of the lower class's last bin, in the
  // middle of the run
  const double split = 0.5 * (first + last);
  return integral ? lo + split + 0.5 : lo + (split + 1) * width;
}

json scene_for_volume(const fs::path& path, const Volume& v) {
  const double t = otsu_threshold(v);
  // whole numbers for integer data (what a person would write), else 6 significant digits
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", t);
  const json shown =
      v.type != VoxelType::float32 ? json(static_cast<long long>(std::llround(t))) : json(std::strtod(text, nullptr));
  return json{{"volume", {{"path", fs::absolute(path).lexically_normal().string()}}},
              {"transfer_function", {{"preset", "threshold"}, {"threshold", shown}, {"max_opacity", 0.5}}},
              {"camera", {{"projection", "orthographic"}, {"azimuth", 30}, {"elevation", 20}}},
              {"image", {{"width", 512}, {"height", 512}}},
              {"render", {{"early_termination", 1e-4}, {"skip_empty", true}}}};
}

json scene_for_volume(const fs::path& path) { return scene_for_volume(path, read_volume(path)); }

}  // namespace parz::sweep
