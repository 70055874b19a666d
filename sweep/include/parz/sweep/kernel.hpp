// The RZSweep kernel (design §3.3-§3.7). A Classification marks the active cells of a
// volume under a transfer function (camera-independent, reusable across frames). A Frame
// binds it to a camera and render settings and renders any pixel rect: the rect's shaft
// (active cells whose screen footprint meets it, found through bricks binned in screen
// space), a sweep of their vertices in (depth, index) order, each vertex projecting the 3
// faces it owns into the rect, and per-pixel front-to-back compositing of fragments in the
// strict order (depth, axis, face id). A fragment is composited as soon as no later face can
// precede it (its depth is below the owner depth of the face just projected; fragment depths
// are clamped into their face's vertex-depth range, so that rule holds exactly and no margin
// is needed), which bounds memory. Every pixel is computed by the same arithmetic whichever
// rect contains it, so any tiling gives the same bits.
//
// Thread-safety: Classification and Frame are immutable after construction; render(),
// render_oracle() and render_reference() may run concurrently on disjoint rects of one Image.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <vector>

#include "parz/sweep/camera.hpp"
#include "parz/sweep/image.hpp"
#include "parz/sweep/scene.hpp"
#include "parz/sweep/transfer_function.hpp"
#include "parz/sweep/volume.hpp"

namespace parz::sweep {

struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int width() const { return x1 - x0; }
  int height() const { return y1 - y0; }
  bool empty() const { return x1 <= x0 || y1 <= y0; }
};

struct SweepCounters {
  std::uint64_t points = 0;            ///< vertices swept
  std::uint64_t faces = 0;             ///< faces projected onto a live (not terminated) pixel
  std::uint64_t fragments = 0;         ///< fragments kept
  std::uint64_t segments = 0;          ///< segments integrated
  std::uint64_t early_terminated = 0;  ///< pixels stopped by early termination
  std::uint64_t peak_pending = 0;      ///< largest number of fragments held at once
  std::uint64_t pending_capacity = 0;  ///< fragment slots allocated (bounded-memory figure)
  SweepCounters& operator+=(const SweepCounters& o);
};

/// Which cells hold anything visible (design §3.3). Cells touching a NaN/Inf sample are
/// inactive (transparent). Built once per (volume, transfer function).
class Classification {
 public:
  Classification(const Volume& volume, const TransferFunction& tf);
  const Volume& volume() const { return *vol_; }
  const TransferFunction& transfer_function() const { return *tf_; }
  bool has_cells() const { return nc_[0] > 0 && nc_[1] > 0 && nc_[2] > 0; }
  const std::array<std::int64_t, 3>& cells() const { return nc_; }
  bool active(std::int64_t ci, std::int64_t cj, std::int64_t ck) const {
    const std::uint64_t w = active_[static_cast<std::size_t>((ci >> 2) + nw_[0] * ((cj >> 2) + nw_[1] * (ck >> 2)))];
    return (w >> ((ci & 3) | (cj & 3) << 2 | (ck & 3) << 4)) & 1;
  }
  std::uint64_t active_cells() const { return active_count_; }
  /// Any active cell among (x..x+1, y..y+1, z..z+1), for x, y, z from -1 (cells outside the
  /// grid count as inactive): the 8 cells around a face's owner-side edges in one lookup.
  bool block_active(std::int64_t x, std::int64_t y, std::int64_t z) const {
    return block_[static_cast<std::size_t>((x + 1) + (nc_[0] + 1) * ((y + 1) + (nc_[1] + 1) * (z + 1)))] != 0;
  }
  /// block_active(x - 1, y, z) for x = 0 .. cells x as row[x] != 0, row = block_row(y, z).
  const std::uint8_t* block_row(std::int64_t y, std::int64_t z) const {
    return block_.data() + static_cast<std::size_t>((nc_[0] + 1) * ((y + 1) + (nc_[1] + 1) * (z + 1)));
  }
  /// Cells per side of the sweep's bricks.
  static constexpr std::int64_t kBrick = 8;
  /// Any active cell in brick (bi, bj, bk), bricks numbered bi + nbx (bj + nby bk) with
  /// nbx = ceil(cells x / kBrick): camera-independent, so found here once.
  bool brick_active(std::size_t id) const { return brick_[id] != 0; }
  /// Cells per side of the blocks empty_distance() measures.
  static constexpr std::int64_t kDistanceBlock = 2;
  /// Per block of 2x2x2 cells, numbered (i>>1) + bx ((j>>1) + by (k>>1)) with bx, by =
  /// ceil(cells / 2), the chessboard distance in blocks to the nearest block holding an
  /// active cell, capped at 255 (0: the block holds one; 255 also when none is active).
  /// A cell in a block at distance D >= 1 lies at least kDistanceBlock (D - 1) + 1 cells
  /// (chessboard) from every active cell. Built on first use (the ray traversal's empty-space skipping), once;
  /// thread-safe.
  const std::vector<std::uint8_t>& empty_distance() const;

 private:
  const Volume* vol_;
  const TransferFunction* tf_;
  std::array<std::int64_t, 3> nc_{0, 0, 0};
  std::int64_t nw_[3] = {0, 0, 0};     // words per axis: one 64-bit word holds 4x4x4 cells
  std::vector<std::uint64_t> active_;  // bit (i&3 | (j&3)<<2 | (k&3)<<4) of word (i>>2, j>>2, k>>2)
  std::vector<std::uint8_t> block_;
  std::vector<std::uint8_t> brick_;
  std::uint64_t active_count_ = 0;
  struct Lazy {
    std::once_flag once;
    std::vector<std::uint8_t> distance;
  };
  std::unique_ptr<Lazy> lazy_ = std::make_unique<Lazy>();
};

class Frame {
 public:
  Frame(const Classification& cls, const Camera& camera, const RenderSettings& settings);
  ~Frame();
  Frame(const Frame&) = delete;
  Frame& operator=(const Frame&) = delete;

  /// Sweep `rect` into `image` (which must have the camera's size). When `exact` is given
  /// (width*height*4 doubles), the double accumulators are written there too (for tests).
  /// A rect wider or taller than 64 pixels is swept in blocks of at most 64x64, so that its
  /// working set stays in the cache; the bits are those of any tiling.
  SweepCounters render(const PixelRect& rect, Image& image, std::vector<double>* exact = nullptr) const;
  /// Hands out the bands of one task: full-width row ranges of its rect, top to bottom, or
  /// nullopt when there are no more. Called again only after the last band is written.
  using BandFeed = std::function<std::optional<PixelRect>()>;
  /// Render the bands `next` hands out, all inside `task`, with the bits render() gives each
  /// band, but sharing the task's shaft: each of its blocks (those render(task) would sweep)
  /// finds and sorts its shaft once, when the first band reaches it, and each band projects
  /// only the vertices whose faces reach its rows. Points count once per block, as for
  /// render(task). Throws std::invalid_argument for a band that is not full-width rows of
  /// `task` below the previous band.
  SweepCounters render_bands(const PixelRect& task, Image& image, const BandFeed& next) const;
  /// The block side render() sweeps large rects in (cost models split rects the same way).
  static constexpr int kBlockPixels = 64;
  /// Samples per axis the kernel handles (its packed vertex keys have 20 bits per axis).
  static constexpr std::int64_t kMaxAxisSamples = (std::int64_t{1} << 20) - 1;
  /// Independent 3D-DDA ray caster sharing the crossing and integration functions: must give
  /// the same bits as render().
  SweepCounters render_oracle(const PixelRect& rect, Image& image) const;
  /// Points (vertices) that project into each rect, for all rects from one pass.
  std::vector<double> estimate_points(std::span<const PixelRect> rects) const;

  const Camera& camera() const { return *cam_; }
  const RenderSettings& settings() const { return settings_; }
  double setup_s() const { return setup_s_; }

  struct Impl;

 private:
  const Classification* cls_;
  const Camera* cam_;
  RenderSettings settings_;
  double setup_s_ = 0;
  Impl* impl_;
};

/// Converged reference (design §3.6): the trilinear field sampled every `step` cells (in
/// units of the smallest spacing) in double, midpoint rule, no early termination.
void render_reference(const Classification& cls, const Camera& camera, const PixelRect& rect, Image& image,
                      double step = 1.0 / 32);

}  // namespace parz::sweep
