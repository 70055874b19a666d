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
        const float c[8] = {s[b],       s[b + 1],       s[b + nx],       s[b + nx + 1],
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
  auto bidx = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
    return static_cast<std::size_t>(x + bx * (y + by * z));
  };
  for (std::int64_t k = 0; k < nc_[2]; ++k)
    for (std::int64_t j = 0; j < nc_[1]; ++j)
      for (std::int64_t i = 0; i < nc_[0]; ++i)
        if (active(i, j, k))
          for (int q = 0; q < 8; ++q)  // the blocks whose min corner is (i,j,k) minus 0 or 1 per axis
            block_[bidx(i + 1 - (q & 1), j + 1 - ((q >> 1) & 1), k + 1 - ((q >> 2) & 1))] = 1;
}

const std::vector<std::uint8_t>& Classification::empty_distance() const {
  std::call_once(lazy_->once, [&] {
    if (!has_cells()) return;
    const std::int64_t bx = (nc_[0] + 1) / 2, by = (nc_[1] + 1) / 2, bz = (nc_[2] + 1) / 2;
    // the blocks with a border of one at 255 all round, so that no neighbour needs a bounds test
    const std::int64_t px = bx + 2, py = by + 2;
    std::vector<std::uint8_t> g(static_cast<std::size_t>(px * py * (bz + 2)), 255);
    auto row = [&](std::int64_t y, std::int64_t z) { return g.data() + 1 + px * ((y + 1) + py * (z + 1)); };
    // a word holds 4x4x4 cells, so 2x2x2 blocks: the bits of sub-block (sx, sy, sz)
    static_assert(kDistanceBlock == 2, "the blocks are read as sub-blocks of the 4x4x4-cell words");
    std::uint64_t mask[8] = {};
    for (int bit = 0; bit < 64; ++bit) {
      const int i = bit & 3, j = (bit >> 2) & 3, k = (bit >> 4) & 3;
      mask[(i >> 1) | (j >> 1) << 1 | (k >> 1) << 2] |= std::uint64_t{1} << bit;
    }
    for (std::int64_t wk = 0; wk < nw_[2]; ++wk)
      for (std::int64_t wj = 0; wj < nw_[1]; ++wj)
        for (std::int64_t wi = 0; wi < nw_[0]; ++wi) {
          const std::uint64_t w = active_[static_cast<std::size_t>(wi + nw_[0] * (wj + nw_[1] * wk))];
          if (w == 0) continue;
          for (int q = 0; q < 8; ++q)  // active bits lie inside the grid, so the block does too
            if (w & mask[q]) row(2 * wj + (q >> 1 & 1), 2 * wk + (q >> 2))[2 * wi + (q & 1)] = 0;
        }
    // The chessboard distance is the path length over the 26 neighbours, so two raster passes
    // with unit steps give it exactly (Rosenfeld and Pfaltz): forward over the 13 neighbours
    // before a block in raster order, then backward over the 13 after it. Per row, the 12 in
    // rows already finished are taken first (a loop the compiler vectorises), then the one
    // before it in the row, in order.
    std::vector<std::uint8_t> near(static_cast<std::size_t>(bx));
    auto plus1 = [](std::uint8_t v) { return static_cast<std::uint8_t>(std::min<int>(v, 254) + 1); };
    for (int pass = 0; pass < 2; ++pass) {
      const std::int64_t s = pass == 0 ? -1 : 1;
      for (std::int64_t zz = 0; zz < bz; ++zz)
        for (std::int64_t yy = 0; yy < by; ++yy) {
          const std::int64_t z = pass == 0 ? zz : bz - 1 - zz, y = pass == 0 ? yy : by - 1 - yy;
          const std::uint8_t* r0 = row(y + s, z);      // the row before, in this plane
          const std::uint8_t* r1 = row(y - 1, z + s);  // three rows of the plane before
          const std::uint8_t* r2 = row(y, z + s);
          const std::uint8_t* r3 = row(y + 1, z + s);
          for (std::int64_t i = 0; i < bx; ++i) {
            std::uint8_t m = 255;
            for (std::int64_t dx = -1; dx <= 1; ++dx) m = std::min({m, r0[i + dx], r1[i + dx], r2[i + dx], r3[i + dx]});
            near[static_cast<std::size_t>(i)] = plus1(m);
          }
          std::uint8_t* self = row(y, z);
          if (pass == 0)
            for (std::int64_t i = 0; i < bx; ++i)
              self[i] = std::min({self[i], near[static_cast<std::size_t>(i)], plus1(self[i - 1])});
          else
            for (std::int64_t i = bx - 1; i >= 0; --i)
              self[i] = std::min({self[i], near[static_cast<std::size_t>(i)], plus1(self[i + 1])});
        }
    }
    auto& d = lazy_->distance;
    d.resize(static_cast<std::size_t>(bx * by * bz));
    for (std::int64_t z = 0; z < bz; ++z)
      for (std::int64_t y = 0; y < by; ++y) std::copy_n(row(y, z), bx, d.data() + bx * (y + by * z));
  });
  return lazy_->distance;
}

}  // namespace parz::sweep
