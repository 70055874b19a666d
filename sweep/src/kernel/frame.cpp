// A frame's set-up (bricks binned on screen, footprint offsets: Frame::Impl's constructor is
// in frame_impl.hpp) and the public Frame: render in blocks, the oracle, point estimates.
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <string>

#include "frame_impl.hpp"

namespace parz::sweep {

SweepCounters& SweepCounters::operator+=(const SweepCounters& o) {
  points += o.points;
  faces += o.faces;
  fragments += o.fragments;
  segments += o.segments;
  early_terminated += o.early_terminated;
  peak_pending = std::max(peak_pending, o.peak_pending);
  pending_capacity = std::max(pending_capacity, o.pending_capacity);
  return *this;
}

Frame::Frame(const Classification& cls, const Camera& camera, const RenderSettings& settings)
    : cls_(&cls), cam_(&camera), settings_(settings) {
  const auto t0 = std::chrono::steady_clock::now();
  impl_ = new Impl(cls, camera, settings);
  // The rays' points counter reads a per-frame table of vertex positions (points_in): built
  // here, in the frame's set-up, rather than by whichever task asks first, so that no tile's
  // measured cost carries it.
  if (settings.traversal == Traversal::rays) impl_->build_points_table();
  setup_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
Frame::~Frame() { delete impl_; }

SweepCounters Frame::render(const PixelRect& rect, Image& image, std::vector<double>* exact) const {
  check_rect(rect, image, *cam_);
  PARZ_CHECK(
      !exact || exact->size() == static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 4,
      "exact buffer must hold width*height*4 doubles");
  if (rect.empty()) return {};
  if (settings_.traversal == Traversal::rays) return impl_->rays(rect, image, exact);  // per pixel: no blocks
  // A large rect is swept in blocks of at most kBlock x kBlock pixels: one block's pixel state
  // and fragments stay in the cache (a 512x512 rect in one sweep holds 50 MB of them), and
  // tile invariance makes the bits the same. The counters add up over the blocks (points on
  // block edges count once per block).
  const int nx = (rect.width() + kBlock - 1) / kBlock, ny = (rect.height() + kBlock - 1) / kBlock;
  if (nx * ny == 1) return impl_->sweep(rect, image, exact);
  SweepCounters k;
  for (int by = 0; by < ny; ++by)
    for (int bx = 0; bx < nx; ++bx) {
      const PixelRect b{rect.x0 + static_cast<int>(static_cast<std::int64_t>(rect.width()) * bx / nx),
                        rect.y0 + static_cast<int>(static_cast<std::int64_t>(rect.height()) * by / ny),
                        rect.x0 + static_cast<int>(static_cast<std::int64_t>(rect.width()) * (bx + 1) / nx),
                        rect.y0 + static_cast<int>(static_cast<std::int64_t>(rect.height()) * (by + 1) / ny)};
      k += impl_->sweep(b, image, exact);
    }
  return k;
}

SweepCounters Frame::render_oracle(const PixelRect& rect, Image& image) const {
  check_rect(rect, image, *cam_);
  if (rect.empty()) return {};
  return impl_->oracle(rect, image);
}

double Frame::Impl::points_in(const PixelRect& r) const {
  build_points_table();
  if (r.empty()) return 0;
  const int w = cam.width();
  auto at = [&](int x, int y) { return points_sat[static_cast<std::size_t>(y) * (w + 1) + x]; };
  return at(r.x1, r.y1) - at(r.x0, r.y1) - at(r.x1, r.y0) + at(r.x0, r.y0);
}

void Frame::Impl::build_points_table() const {
  const int w = cam.width(), h = cam.height();
  std::call_once(points_once, [&] {
    // One pass over the vertices of live cells: a count per pixel, then a summed-area table.
    // The counts go to integer slots local to this pass, not to the table's doubles: with the
    // counts in a member, the compiler had to assume every increment could change the
    // projection's coefficients, and reloaded and recomputed them per vertex. 32-bit slots
    // (half the doubles' cache footprint) wherever no pixel can hold 2^32 vertices, that is
    // below 2^32 vertices in all (a 1625^3 grid); 64-bit ones above.
    const std::size_t stride = static_cast<std::size_t>(w) + 1;
    const std::size_t slots = stride * (static_cast<std::size_t>(h) + 1);
    points_sat.assign(slots, 0.0);
    if (!cls.has_cells()) return;
    const auto vertices =
        static_cast<std::uint64_t>(n[0]) * static_cast<std::uint64_t>(n[1]) * static_cast<std::uint64_t>(n[2]);
    if (vertices < (std::uint64_t{1} << 32)) count_points<std::uint32_t>();
    else count_points<std::uint64_t>();
  });
}

template <class Count>
void Frame::Impl::count_points() const {
  const int w = cam.width(), h = cam.height();
  const std::size_t stride = static_cast<std::size_t>(w) + 1;
  std::vector<Count> cnt(points_sat.size(), 0);
  Count* const c = cnt.data();
  const double fw = w, fh = h;
  auto count = [c, stride, fw, fh](double px, double py) {
    const double fx = std::floor(px), fy = std::floor(py);
    if (fx < 0 || fy < 0 || fx >= fw || fy >= fh) return;
    ++c[static_cast<std::size_t>(fy + 1) * stride + static_cast<std::size_t>(fx + 1)];
  };
  // Orthographic: project()'s sum (origin + i a_i) + j a_j + k a_k with its first term per
  // i computed once and the products j a_j, k a_k once per row (the same bits); a row of
  // vertices with no live cell around is passed over by its bricks.
  std::vector<std::array<double, 2>> row_x;
  if (!cam.perspective()) {
    row_x.resize(static_cast<std::size_t>(n[0]));
    for (std::int64_t i = 0; i < n[0]; ++i) {
      const double fi = static_cast<double>(i);
      row_x[static_cast<std::size_t>(i)] = {aff0[0] + fi * aff[0][0], aff0[1] + fi * aff[0][1]};
    }
  }
  // per (brick y, brick z), any live brick along x
  std::vector<std::uint8_t> brick_row(static_cast<std::size_t>(nb[1] * nb[2]), 0);
  for (std::int64_t bk = 0; bk < nb[2]; ++bk)
    for (std::int64_t bj = 0; bj < nb[1]; ++bj)
      for (std::int64_t bi = 0; bi < nb[0]; ++bi)
        if (cls.brick_active(static_cast<std::size_t>(bi + nb[0] * (bj + nb[1] * bk))))
          brick_row[static_cast<std::size_t>(bj + nb[1] * bk)] = 1;
  auto row_near_live = [&](std::int64_t j, std::int64_t k) {  // a vertex's cells are j-1..j, k-1..k
    for (std::int64_t cz = std::max<std::int64_t>(k - 1, 0); cz <= std::min(k, nc[2] - 1); ++cz)
      for (std::int64_t cy = std::max<std::int64_t>(j - 1, 0); cy <= std::min(j, nc[1] - 1); ++cy)
        if (brick_row[static_cast<std::size_t>(cy / kBrick + nb[1] * (cz / kBrick))]) return true;
    return false;
  };
  // f(i) for each i in [0, n) with live[i] != 0 (every i when live is null); eight flags at a
  // time are passed over when all are zero (a row's dead stretches outnumber its live ones)
  auto for_live = [](const std::uint8_t* live, std::int64_t n, auto&& f) {
    if (!live) {
      for (std::int64_t i = 0; i < n; ++i) f(i);
      return;
    }
    std::int64_t i = 0;
    for (; i + 8 <= n; i += 8) {
      std::uint64_t word;
      std::memcpy(&word, live + i, sizeof word);
      if (word == 0) continue;
      for (std::int64_t q = i; q < i + 8; ++q)
        if (live[q]) f(q);
    }
    for (; i < n; ++i)
      if (live[i]) f(i);
  };
  const bool skip = set.skip_empty, persp = cam.perspective();
  const std::int64_t ni = n[0];
  const std::array<double, 2>* const rx = row_x.data();
  const double a10 = aff[1][0], a11 = aff[1][1], a20 = aff[2][0], a21 = aff[2][1];
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j) {
      if (skip && !row_near_live(j, k)) continue;
      // a vertex's 8 incident cells are the block whose min corner is (i-1, j-1, k-1);
      // without skipping every vertex of a volume with cells is swept
      const std::uint8_t* const live = skip ? cls.block_row(j - 1, k - 1) : nullptr;
      const double fj = static_cast<double>(j), fk = static_cast<double>(k);
      if (persp) {
        for_live(live, ni, [&](std::int64_t i) {
          const auto p = project(i, j, k);
          count(p[0], p[1]);
        });
      } else {
        const double y0 = fj * a10, y1 = fj * a11, z0 = fk * a20, z1 = fk * a21;
        for_live(live, ni, [&](std::int64_t i) { count(rx[i][0] + y0 + z0, rx[i][1] + y1 + z1); });
      }
    }
  for (std::size_t y = 1; y <= static_cast<std::size_t>(h); ++y)
    for (std::size_t x = 1; x < stride; ++x) {
      const std::size_t i = y * stride + x;
      points_sat[i] =
          static_cast<double>(c[i]) + (points_sat[i - 1] + points_sat[i - stride] - points_sat[i - stride - 1]);
    }
}

std::vector<double> Frame::estimate_points(std::span<const PixelRect> rects) const {
  std::vector<double> out;
  out.reserve(rects.size());
  for (const auto& r : rects) out.push_back(impl_->points_in(r));
  return out;
}

}  // namespace parz::sweep
