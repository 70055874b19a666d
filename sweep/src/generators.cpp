#include "parz/sweep/generators.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "parz/base/error.hpp"
#include "parz/sweep/volume_io.hpp"

namespace parz::sweep {
namespace {

/// Allocate a float32 volume and fill it from f(x, y, z) with coordinates in [-1,1]^3
/// (vertex 0 at -1, vertex n-1 at +1; a 1-vertex axis sits at 0).
template <class F>
Volume generate(const std::string& name, Dims size, F&& f) {
  checked_sample_count("generator " + name + " (volume.size)", size, LoadOptions{});
  Volume v;
  v.dims = size;
  v.type = VoxelType::float32;
  v.origin = "generator:" + name;
  v.samples.resize(static_cast<std::size_t>(v.count()));
  auto coord = [](std::int64_t i, std::int64_t n) {
    return n == 1 ? 0.0 : -1.0 + 2.0 * static_cast<double>(i) / static_cast<double>(n - 1);
  };
  std::size_t idx = 0;
  for (std::int64_t k = 0; k < size[2]; ++k)
    for (std::int64_t j = 0; j < size[1]; ++j)
      for (std::int64_t i = 0; i < size[0]; ++i)
        v.samples[idx++] = static_cast<float>(f(coord(i, size[0]), coord(j, size[1]), coord(k, size[2]), i, j, k));
  v.update_statistics();
  return v;
}

}  // namespace

Volume marschner_lobb(Dims size, double fM, double alpha) {
  using std::numbers::pi;
  return generate("marschner-lobb", size, [&](double x, double y, double z, auto, auto, auto) {
    const double r = std::sqrt(x * x + y * y);
    const double rho_r = std::cos(2 * pi * fM * std::cos(pi * r / 2));
    return (1 - std::sin(pi * z / 2) + alpha * (1 + rho_r)) / (2 * (1 + alpha));
  });
}

std::vector<Blob> default_blobs() {
  // An off-centre cluster in one corner plus one faint far blob: most of the
  // opaque material projects into a few tiles.
  return {{{0.30, 0.32, 0.40}, 0.10, 1.0},
          {{0.22, 0.25, 0.55}, 0.07, 0.9},
          {{0.38, 0.20, 0.30}, 0.06, 0.8},
          {{0.75, 0.78, 0.70}, 0.05, 0.4}};
}

Volume gaussian_blobs(Dims size, const std::vector<Blob>& blobs) {
  for (const auto& b : blobs)
    if (!(b.sigma > 0) || !std::isfinite(b.sigma) || !std::isfinite(b.amplitude))
      throw InputError("generator blobs: sigma must be positive and finite, amplitude finite");
  return generate("blobs", size, [&](double x, double y, double z, auto, auto, auto) {
    double s = 0;
    for (const auto& b : blobs) {
      const double dx = (x + 1) / 2 - b.centre[0], dy = (y + 1) / 2 - b.centre[1], dz = (z + 1) / 2 - b.centre[2];
      s += b.amplitude * std::exp(-(dx * dx + dy * dy + dz * dz) / (2 * b.sigma * b.sigma));
    }
    return s;
  });
}

Volume constant_cube(Dims size, double value) {
  if (!std::isfinite(value)) throw InputError("generator constant: value must be finite");
  return generate("constant", size, [&](auto, auto, auto, auto, auto, auto) { return value; });
}

Volume checkerboard(Dims size, std::int64_t period, double low, double high) {
  if (period < 1) throw InputError("generator checkerboard: period must be >= 1, got " + std::to_string(period));
  return generate("checkerboard", size, [&](auto, auto, auto, std::int64_t i, std::int64_t j, std::int64_t k) {
    return ((i / period + j / period + k / period) % 2 == 0) ? low : high;
  });
}

Volume spherical_shell(Dims size, double radius, double thickness) {
  if (!(thickness > 0) || !std::isfinite(radius) || !std::isfinite(thickness))
    throw InputError("generator shell: thickness must be positive, radius finite");
  return generate("shell", size, [&](double x, double y, double z, auto, auto, auto) {
    const double r = std::sqrt(x * x + y * y + z * z);
    return std::max(0.0, 1.0 - std::abs(r - radius) / thickness);
  });
}

}  // namespace parz::sweep
