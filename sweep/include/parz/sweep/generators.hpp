// Procedural volumes for tests and the built-in default scene. All produce float32 volumes
// of the requested size (each dimension >= 1) with unit spacing unless given; the same
// parameters always give the same bits.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "parz/sweep/volume.hpp"

namespace parz::sweep {

using Dims = std::array<std::int64_t, 3>;

/// Marschner-Lobb test signal on [-1,1]^3: rho = (1 - sin(pi z / 2) + alpha (1 + cos(2 pi fM
/// cos(pi r / 2)))) / (2 (1 + alpha)), r = sqrt(x^2 + y^2). Values in [0, 1].
Volume marschner_lobb(Dims size, double fM = 6.0, double alpha = 0.25);

struct Blob {
  std::array<double, 3> centre;  ///< in [0,1]^3 of the bounding box
  double sigma;                  ///< in units of the box (fraction of the largest extent)
  double amplitude;
};
/// An off-centre cluster of blobs: most of the work lands in a few tiles (real load imbalance).
std::vector<Blob> default_blobs();
/// Sum of Gaussian blobs, sum_b amplitude_b exp(-|p - c_b|^2 / (2 sigma_b^2)).
Volume gaussian_blobs(Dims size, const std::vector<Blob>& blobs = default_blobs());

Volume constant_cube(Dims size, double value);

/// Cubes of `period` voxels alternating between `low` and `high`.
Volume checkerboard(Dims size, std::int64_t period, double low = 0.0, double high = 1.0);

/// Spherical shell of radius `radius` (fraction of the half box) with a linear fall-off of
/// half-width `thickness`: value = max(0, 1 - |r - radius| / thickness).
Volume spherical_shell(Dims size, double radius = 0.7, double thickness = 0.1);

}  // namespace parz::sweep
