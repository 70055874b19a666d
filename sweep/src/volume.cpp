#include "parz/sweep/volume.hpp"

#include <cmath>
#include <algorithm>
#include <cstring>
#include <limits>

namespace parz::sweep {

std::string_view to_string(VoxelType t) {
  switch (t) {
    case VoxelType::uint8: return "uint8";
    case VoxelType::uint16: return "uint16";
    case VoxelType::int16: return "int16";
    case VoxelType::float32: return "float32";
  }
  return "?";
}

std::size_t voxel_bytes(VoxelType t) {
  switch (t) {
    case VoxelType::uint8: return 1;
    case VoxelType::uint16:
    case VoxelType::int16: return 2;
    case VoxelType::float32: return 4;
  }
  return 0;
}

std::array<double, 3> Volume::extent() const {
  return {static_cast<double>(dims[0] - 1) * spacing[0], static_cast<double>(dims[1] - 1) * spacing[1],
          static_cast<double>(dims[2] - 1) * spacing[2]};
}

void Volume::update_statistics() {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  non_finite_count = 0;
  first_non_finite = -1;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const float v = samples[i];
    if (!std::isfinite(v)) {
      if (non_finite_count++ == 0) first_non_finite = static_cast<std::int64_t>(i);
      continue;
    }
    lo = std::min(lo, static_cast<double>(v));
    hi = std::max(hi, static_cast<double>(v));
  }
  if (lo > hi) lo = hi = 0.0;  // empty or all non-finite
  value_min = lo;
  value_max = hi;
}

std::vector<std::uint64_t> histogram(const Volume& v, int bins) {
  std::vector<std::uint64_t> h(static_cast<std::size_t>(std::max(bins, 1)), 0);
  const double range = v.value_max - v.value_min;
  for (const float s : v.samples) {
    if (!std::isfinite(s)) continue;
    std::size_t b = range > 0 ? static_cast<std::size_t>((s - v.value_min) / range * static_cast<double>(h.size())) : 0;
    h[std::min(b, h.size() - 1)]++;
  }
  return h;
}

std::vector<unsigned char> to_bytes(const Volume& v) {
  const std::size_t n = v.samples.size();
  std::vector<unsigned char> out(n * voxel_bytes(v.type));
  for (std::size_t i = 0; i < n; ++i) {
    const float s = v.samples[i];
    switch (v.type) {
      case VoxelType::uint8: out[i] = static_cast<unsigned char>(s); break;
      case VoxelType::uint16: {
        const auto u = static_cast<std::uint16_t>(s);
        out[2 * i] = static_cast<unsigned char>(u & 0xff);
        out[2 * i + 1] = static_cast<unsigned char>(u >> 8);
        break;
      }
      case VoxelType::int16: {
        const auto u = static_cast<std::uint16_t>(static_cast<std::int16_t>(s));
        out[2 * i] = static_cast<unsigned char>(u & 0xff);
        out[2 * i + 1] = static_cast<unsigned char>(u >> 8);
        break;
      }
      case VoxelType::float32: {
        std::uint32_t u;
        std::memcpy(&u, &s, 4);
        for (int b = 0; b < 4; ++b) out[4 * i + b] = static_cast<unsigned char>((u >> (8 * b)) & 0xff);
        break;
      }
    }
  }
  return out;
}

}  // namespace parz::sweep
