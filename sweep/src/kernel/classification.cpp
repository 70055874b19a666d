// Which cells hold anything visible under a transfer function (design §3.3): camera-
// independent, built once per (volume, transfer function) and shared by every frame.
#include <algorithm>
#include <cmath>

#include "parz/sweep/kernel.hpp"

namespace parz::sweep {

Classification::Classification(const Volume& volume, const TransferFunction& tf) : vol_(&volume), tf_(&tf) {
  for (int a = 0; a < 3; ++a) nc_[a] = std::max<std::int64_t>(0, volume.dims[a] - 1);
  if (!has_cells()) return;
  for (int a = 0; a < 3; ++a) nw_[a] = (nc_[a] + 3) / 4;
  active_.assign(static_cast<std::size_t>(nw_[0] * nw_[1] * nw_[2]), 0);
  const std::int64_t nbx = (nc_[0] + kBrick - 1) / kBrick, nby = (nc_[1] + kBrick - 1) / kBrick;
  brick_.assign(static_cast<std::size_t>(nbx * nby * ((nc_[2] + kBrick - 1) / kBrick)), 0);
  const std::int64_t nx = volume.dims[0], nxy = volume.dims[0] * volume.dims[1];
  const float* s = volume.samples.data();
  for (std::int64_t k = 0; k < nc_[2]; ++k)
    for (std::int64_t j = 0; j < nc_[1]; ++j)
      for (std::int64_t i = 0; i < nc_[0]; ++i) {
        const std::int64_t b = i + nx * j + nxy * k;
        const float c[8] = {s[b], s[b + 1], s[b + nx], s[b + nx + 1],
                            s[b + nxy], s[b + nxy + 1], s[b + nxy + nx], s[b + nxy + nx + 1]};
        float lo = c[0], hi = c[0];
        bool finite = true;
        for (float x : c) {
          finite = finite && std::isfinite(x);
          lo = std::min(lo, x);
          hi = std::max(hi, x);
        }
        if (finite && tf.any_opacity(lo, hi)) {
          active_[static_cast<std::size_t>((i >> 2) + nw_[0] * ((j >> 2) + nw_[1] * (k >> 2)))] |=
              std::uint64_t{1} << ((i & 3) | (j & 3) << 2 | (k & 3) << 4);
          brick_[static_cast<std::size_t>(i / kBrick + nbx * (j / kBrick + nby * (k / kBrick)))] = 1;
          ++active_count_;
        }
      }
  // block_[x+1, y+1, z+1] = OR of the cells (x..x+1, y..y+1, z..z+1): dilate along each axis
  const std::int64_t bx = nc_[0] + 1, by = nc_[1] + 1, bz = nc_[2] + 1;
  block_.assign(static_cast<std::size_t>(bx * by * bz), 0);
  auto bidx = [&](std::int64_t x, std::int64_t y, std::int64_t z) { return static_cast<std::size_t>(x + bx * (y + by * z)); };
  for (std::int64_t k = 0; k < nc_[2]; ++k)
    for (std::int64_t j = 0; j < nc_[1]; ++j)
      for (std::int64_t i = 0; i < nc_[0]; ++i)
        if (active(i, j, k))
          for (int q = 0; q < 8; ++q)  // the blocks whose min corner is (i,j,k) minus 0 or 1 per axis
            block_[bidx(i + 1 - (q & 1), j + 1 - ((q >> 1) & 1), k + 1 - ((q >> 2) & 1))] = 1;
}

}  // namespace parz::sweep
