// Volume: a regular grid of scalar samples (x fastest) with positive spacing.
// Vertex (i,j,k) sits at (i*sx, j*sy, k*sz). Samples are kept as float (every supported
// voxel type converts exactly); the original voxel type is remembered for reporting and
// for reproducing the file's bytes. Immutable after construction; safe to share across threads.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace parz::sweep {

/// Accepted grid spacings. Outside them the camera's coordinates overflow or lose every
/// digit (a spacing of 1e300 makes the extent infinite); any physical unit, metres for
/// electron microscopy to parsecs, fits with room to spare.
constexpr double kMinSpacing = 1e-12, kMaxSpacing = 1e12;

enum class VoxelType { uint8, uint16, int16, float32 };

std::string_view to_string(VoxelType t);
/// Bytes per voxel in a file of this type.
std::size_t voxel_bytes(VoxelType t);

/// What to do with NaN/Inf samples in float data.
enum class NonFinitePolicy { reject, transparent };

struct Volume {
  std::array<std::int64_t, 3> dims{0, 0, 0};
  std::array<double, 3> spacing{1.0, 1.0, 1.0};  ///< in [kMinSpacing, kMaxSpacing]
  VoxelType type = VoxelType::float32;
  std::vector<float> samples;  ///< nx*ny*nz values, x fastest
  double value_min = 0.0;      ///< over finite samples
  double value_max = 0.0;      ///< over finite samples
  std::uint64_t non_finite_count = 0;
  std::int64_t first_non_finite = -1;  ///< linear index of the first NaN/Inf, -1 when none
  std::string origin;                  ///< where it came from (file path or generator name)

  std::int64_t nx() const { return dims[0]; }
  std::int64_t ny() const { return dims[1]; }
  std::int64_t nz() const { return dims[2]; }
  std::int64_t count() const { return dims[0] * dims[1] * dims[2]; }
  std::int64_t index(std::int64_t i, std::int64_t j, std::int64_t k) const { return i + dims[0] * (j + dims[1] * k); }
  float at(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return samples[static_cast<std::size_t>(index(i, j, k))];
  }
  /// World-space extent of the bounding box: (n-1)*spacing per axis.
  std::array<double, 3> extent() const;

  /// Recompute value range and NaN/Inf statistics from the samples.
  void update_statistics();
};

/// Histogram of the finite samples over [value_min, value_max] in `bins` equal bins.
std::vector<std::uint64_t> histogram(const Volume& v, int bins);

/// Little-endian bytes of the samples in the volume's voxel type (what a raw file holds).
std::vector<unsigned char> to_bytes(const Volume& v);

}  // namespace parz::sweep
