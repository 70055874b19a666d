// The shaft of a rect (design §3.4): the live bricks binned under it, then the vertices of
// their live cells whose footprint meets it, each with the faces it projects, sorted into
// the sweep order.
#include <bit>
#include <cmath>
#include <cstddef>

#include "frame_impl.hpp"

namespace parz::sweep {
namespace {

static_assert((kBrick & (kBrick - 1)) == 0 && kBrick * kBrick * kBrick % 64 == 0, "vertex marks: whole words a brick");
constexpr int kBrickShift = std::countr_zero(static_cast<std::uint64_t>(kBrick));
constexpr std::size_t kSlotWords = kBrick * kBrick * kBrick / 64;  // a brick's vertex marks
constexpr std::uint32_t kNoSlot = ~std::uint32_t{0};
static_assert(kShaftPad < 0.25, "the shaft's bin range below widens by a quarter pixel");

constexpr std::size_t kInsertionMax = 16;  // buckets up to this size sorted by insertion

/// The order std::sort would give on (depth, index), in expected linear time: a counting
/// sort into depth buckets (monotone in depth), then a comparison sort inside each bucket.
void sweep_order(std::vector<std::pair<double, std::int64_t>>& v, Workspace& ws) {
  const std::size_t n = v.size();
  if (n < 64) {
    std::sort(v.begin(), v.end());
    return;
  }
  double lo = v[0].first, hi = v[0].first;
  for (const auto& e : v) {
    lo = std::min(lo, e.first);
    hi = std::max(hi, e.first);
  }
  const std::size_t nb = n / 2 + 1;
  const double scale = hi > lo ? static_cast<double>(nb) / (hi - lo) : 0.0;
  auto bucket_of = [nb, lo, scale](double d) {  // by value: lo and hi stay in registers above
    // (d - lo) * scale >= 0: the signed conversion is one instruction, the unsigned one a branch
    return std::min(nb - 1, static_cast<std::size_t>(static_cast<std::int64_t>((d - lo) * scale)));  // monotone in d
  };
  ws.bucket.assign(nb + 1, 0);
  for (const auto& e : v) ++ws.bucket[bucket_of(e.first) + 1];
  for (std::size_t i = 1; i <= nb; ++i) ws.bucket[i] += ws.bucket[i - 1];
  ws.sorted.resize(n);
  for (const auto& e : v) ws.sorted[ws.bucket[bucket_of(e.first)]++] = e;
  // ws.bucket[i] is now the end of bucket i
  std::size_t start = 0;
  for (std::size_t i = 0; i < nb; ++i) {
    const std::size_t end = ws.bucket[i];
    if (end - start > kInsertionMax) {
      std::sort(ws.sorted.begin() + static_cast<std::ptrdiff_t>(start),
                ws.sorted.begin() + static_cast<std::ptrdiff_t>(end));
    } else {
      // a bucket holds 2 on average: insertion in place, with no call (std::sort's set-up
      // for a few elements cost more than the sorting)
      auto* b = ws.sorted.data();
      for (std::size_t m = start + 1; m < end; ++m) {
        const auto e = b[m];
        std::size_t j = m;
        for (; j > start && e < b[j - 1]; --j) b[j] = b[j - 1];
        b[j] = e;
      }
    }
    start = end;
  }
  v.swap(ws.sorted);
}

}  // namespace

void Frame::Impl::build_shaft(const PixelRect& rect, std::vector<Vert>& verts, SweepCounters& k) const {
  Workspace& ws = workspace();
  const Pixels rpx(rect);
  verts.clear();
  if (!cls.has_cells()) return;
  // 1. the shaft: live bricks binned under the rect, then their cells whose footprint meets it
  auto& cand = ws.cand;
  cand.clear();
  {
    // A brick passes the box test below only if its box reaches [x0 + 0.5 - pad, x1 - 0.5 +
    // pad] (the rect's first and last pixel centres, padded), and likewise in y; so only the
    // bins that range meets (taken from x0 + 1/4 to x1 - 1/4: wider, against rounding). A
    // rect on the bin grid's lines, as tiles of 32-pixel multiples are, used to gather the
    // bins on both sides of each line too: 16 bins instead of 4 for a 64-pixel tile.
    const int bx0 = std::clamp(static_cast<int>(std::floor((rect.x0 + 0.25) / kBin)), 0, bins_x - 1);
    const int bx1 = std::clamp(static_cast<int>(std::floor((rect.x1 - 0.25) / kBin)), 0, bins_x - 1);
    const int by0 = std::clamp(static_cast<int>(std::floor((rect.y0 + 0.25) / kBin)), 0, bins_y - 1);
    const int by1 = std::clamp(static_cast<int>(std::floor((rect.y1 - 0.25) / kBin)), 0, bins_y - 1);
    for (int by = by0; by <= by1; ++by)
      for (int bxi = bx0; bxi <= bx1; ++bxi) {
        const auto& bin = bins[static_cast<std::size_t>(by) * bins_x + bxi];
        cand.insert(cand.end(), bin.begin(), bin.end());
      }
    if (bx1 > bx0 || by1 > by0) {  // one bin's list is sorted and unique already
      std::sort(cand.begin(), cand.end());
      cand.erase(std::unique(cand.begin(), cand.end()), cand.end());
    }
  }
  auto brick_of = [&](std::uint32_t id, std::int64_t* b) {  // (bi, bj, bk) of brick id
    b[0] = id % nb[0], b[1] = (id / nb[0]) % nb[1], b[2] = id / (nb[0] * nb[1]);
  };
  std::int64_t lo[3] = {nb[0], nb[1], nb[2]}, hi[3] = {-1, -1, -1};  // in bricks
  auto& bricks = ws.bricks;
  bricks.clear();
  for (const auto id : cand) {
    int xa, xb, ya, yb;
    if (!pixel_range(brick_box[id], kShaftPad, rpx, xa, xb, ya, yb)) continue;
    bricks.push_back(id);
    std::int64_t b[3];
    brick_of(id, b);
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], b[a]);
      hi[a] = std::max(hi[a], b[a]);
    }
  }
  verts.clear();
  if (!bricks.empty()) {
    // Each vertex visited once. Vertex g is owned by brick g / kBrick (a brick's vertices on
    // its upper faces belong to the next brick, which may lie outside the shaft or the grid),
    // and each owner holds one bit per vertex it owns, in kSlotWords words. So the marks cost
    // what the shaft's bricks cost, not what their bounding box in vertices does: a thin
    // oblique shaft's box spans most of the volume, and clearing a byte per vertex of it was
    // the larger part of a small block's set-up (docs/kernel.md).
    const std::int64_t ex[3] = {hi[0] - lo[0] + 2, hi[1] - lo[1] + 2, hi[2] - lo[2] + 2};  // owners
    auto owner_index = [&](std::int64_t bx, std::int64_t by, std::int64_t bz) {
      return static_cast<std::size_t>((bx - lo[0]) + ex[0] * ((by - lo[1]) + ex[1] * (bz - lo[2])));
    };
    ws.owner_slot.assign(static_cast<std::size_t>(ex[0] * ex[1] * ex[2]), kNoSlot);
    ws.mark.clear();  // grows by a cleared slot per owner, as the walk meets them
    std::uint32_t slots = 0;
    std::uint32_t own[8];  // the walked brick's slots, by (dx, dy, dz) of a vertex's owner
    std::int64_t walked[3] = {0, 0, 0};
    // a vertex of the shaft, once: which of its 3 faces are projected is decided here, where
    // the walk is in memory order (in depth order the cell lookups would miss the cache)
    auto visit = [&](std::int64_t gx, std::int64_t gy, std::int64_t gz) {
      const auto q = static_cast<unsigned>(((gx >> kBrickShift) - walked[0]) | ((gy >> kBrickShift) - walked[1]) << 1 |
                                           ((gz >> kBrickShift) - walked[2]) << 2);
      const auto bit =
          static_cast<unsigned>((gx & (kBrick - 1)) + kBrick * ((gy & (kBrick - 1)) + kBrick * (gz & (kBrick - 1))));
      auto& w = ws.mark[static_cast<std::size_t>(own[q]) * kSlotWords + (bit >> 6)];
      const std::uint64_t m = std::uint64_t{1} << (bit & 63);
      if (w & m) return;
      w |= m;
      ++k.points;
      const std::int64_t g[3] = {gx, gy, gz};
      // face_projected for its 3 faces: every vertex visited has a live cell among its 8 (a
      // vertex of a live cell, or one kept by the block map), and those 8 are the cells
      // that decide each of its faces (the block at g - 1). With skipping off, every face
      // that exists is projected. What is left is whether the face exists: it does when
      // the vertex has a cell forward along both of its in-plane axes.
      bool ahead[3];
      for (int a = 0; a < 3; ++a) ahead[a] = fwd[a] > 0 ? g[a] < nc[a] : g[a] > 0;
      const std::int64_t mask =
          (ahead[1] && ahead[2] ? 1 : 0) | (ahead[2] && ahead[0] ? 2 : 0) | (ahead[0] && ahead[1] ? 4 : 0);
#ifndef NDEBUG  // the sanitizer builds check the shortcut against the full rule
      for (int a = 0; a < 3; ++a) {
        const int b = (a + 1) % 3, c = (a + 2) % 3;
        assert(face_projected(a, g[a], fwd[b] > 0 ? g[b] : g[b] - 1, fwd[c] > 0 ? g[c] : g[c] - 1) ==
               ((mask >> a) & 1));
      }
#endif
      if (!mask) return;  // swept, but it owns nothing to project
      verts.emplace_back(vdepth(gx, gy, gz), pack_vertex(g) << 3 | mask);
    };
    // Orthographic, a brick across the rect's edge: a vertex passes the test below only if
    // its screen position p lies in [lo, hi] on both axes (the test's bounds before rounding
    // to pixel centres: necessary, and sufficient when the star is a pixel wide). p is affine
    // along a row of vertices, so that window cuts each row to the vertices that can pass,
    // widened by one on each side against rounding; those are then tested as before. Same
    // vertices, in the same order: the walk no longer tests the whole brick, which for a
    // small rect was most of its set-up (docs/kernel.md).
    const double win_lo[2] = {rpx.x0 + 0.5 - kShaftPad - star_offsets.x1, rpx.y0 + 0.5 - kShaftPad - star_offsets.y1};
    const double win_hi[2] = {rpx.x1 + 0.5 + kShaftPad - star_offsets.x0, rpx.y1 + 0.5 + kShaftPad - star_offsets.y0};
    const double inv_slope[2] = {1.0 / aff[0][0], 1.0 / aff[0][1]};  // the window is widened anyway
    // The per-vertex test: the star's footprint, a fixed offset from the vertex, holds a
    // pixel centre of the rect.
    auto star_passes = [&](const std::array<double, 2>& p) {
      const Box2 bx{p[0] + star_offsets.x0, p[0] + star_offsets.x1, p[1] + star_offsets.y0, p[1] + star_offsets.y1};
      int xa, xb, ya, yb;
      return pixel_range(bx, kShaftPad, rpx, xa, xb, ya, yb);
    };
    // When the star is at least a pixel wide on both axes, the vertices of a row that pass
    // star_passes form one run, so testing inwards from each end of the row finds it. On x
    // the test is max(L, X0) <= min(H, X1), with L = ceil(p + o0 - pad - 1/2), H = floor(p +
    // o1 + pad - 1/2) and X0, X1 the rect's first and last pixel. A footprint a pixel wide
    // has L <= H at every p, so the test is L <= X1 and X0 <= H. L and H are nondecreasing in
    // p (each rounding is monotone), and p is monotone along the row: project() computes
    // ((aff0 + fi a) + fj b) + fk c left to right, with no contraction, each step monotone in
    // fi. So the vertices that pass on x are a run, likewise on y, and so are those that
    // pass both. The same vertices as testing each one: only the tests inside the run are
    // left out.
    const bool star_interval = star_offsets.x1 - star_offsets.x0 >= 1 && star_offsets.y1 - star_offsets.y0 >= 1;
    auto star_row = [&](std::int64_t vy, std::int64_t vz, std::int64_t& xa, std::int64_t& xb) {
      const double fy = static_cast<double>(vy), fz = static_cast<double>(vz);
      double va = static_cast<double>(xa), vb = static_cast<double>(xb);
      for (int s = 0; s < 2; ++s) {
        const double base = aff0[s] + fy * aff[1][s] + fz * aff[2][s], slope = aff[0][s];
        if (std::abs(slope) > 1e-9) {
          double t0 = (win_lo[s] - base) * inv_slope[s], t1 = (win_hi[s] - base) * inv_slope[s];
          if (slope < 0) std::swap(t0, t1);
          if (!(std::isfinite(t0) && std::isfinite(t1))) continue;  // NaN camera: the test decides
          va = std::max(va, std::floor(t0) - 1);
          vb = std::min(vb, std::ceil(t1) + 1);
        } else {  // the row projects to one point on this axis (to 1e-9 px a vertex)
          const double q = base + slope * va;
          if (q < win_lo[s] - 1e-6 || q > win_hi[s] + 1e-6) return false;
        }
      }
      if (!(va <= vb)) return false;
      xa = static_cast<std::int64_t>(va);
      xb = static_cast<std::int64_t>(vb);
      return true;
    };
    for (const auto id : bricks) {
      std::int64_t b[3];
      brick_of(id, b);
      for (int a = 0; a < 3; ++a) walked[a] = b[a];
      for (int q = 0; q < 8; ++q) {  // the brick and the 7 owners of its upper faces
        auto& slot = ws.owner_slot[owner_index(b[0] + (q & 1), b[1] + ((q >> 1) & 1), b[2] + ((q >> 2) & 1))];
        if (slot == kNoSlot) slot = slots++;
        own[q] = slot;
      }
      ws.mark.resize(static_cast<std::size_t>(slots) * kSlotWords, 0);
      const std::int64_t c0[3] = {b[0] * kBrick, b[1] * kBrick, b[2] * kBrick};
      const std::int64_t c1[3] = {std::min(c0[0] + kBrick, nc[0]), std::min(c0[1] + kBrick, nc[1]),
                                  std::min(c0[2] + kBrick, nc[2])};
      // A brick whose footprint lies inside the rect keeps all its live cells untested, and
      // its vertices are walked directly: those with a live incident cell (one block-map
      // lookup; a few more than the live cells' own vertices at the brick's faces). Extra
      // vertices are harmless: the shaft already holds every face that meets the rect's
      // rays, so the faces of extra ones hit none of them (no pixel changes).
      //
      // A brick across the rect's edge, orthographic: its vertices are walked too, each kept
      // when one of its 8 cells is live and their joint footprint (a fixed offset from the
      // vertex) holds a pixel centre of the rect. That keeps every vertex of a live cell
      // whose own footprint does, and a few more, with one test per vertex instead of one
      // per cell and 8 visits.
      const Box2& bb = brick_box[id];
      const bool inside = bb.x0 >= rect.x0 && bb.x1 <= rect.x1 && bb.y0 >= rect.y0 && bb.y1 <= rect.y1;
      if (inside || !cam.perspective()) {
        for (std::int64_t vz = c0[2]; vz <= c1[2]; ++vz)
          for (std::int64_t vy = c0[1]; vy <= c1[1]; ++vy) {
            std::int64_t xa = c0[0], xb = c1[0];
            if (!inside && !star_row(vy, vz, xa, xb)) continue;
            // live[vx]: block_active(vx - 1, vy - 1, vz - 1), the row's lookups from one base
            const std::uint8_t* const live = set.skip_empty ? cls.block_row(vy - 1, vz - 1) : nullptr;
            if (!inside && star_interval) {
              // the vertices that pass form one run [xa, xb] (star_interval): find its ends
#ifndef NDEBUG  // the sanitizer builds check the run against the test of every vertex
              const std::int64_t row_a = xa, row_b = xb;
#endif
              while (xa <= xb && !star_passes(project(xa, vy, vz))) ++xa;
              while (xb > xa && !star_passes(project(xb, vy, vz))) --xb;
#ifndef NDEBUG
              for (std::int64_t vx = row_a; vx <= row_b; ++vx)
                assert(star_passes(project(vx, vy, vz)) == (vx >= xa && vx <= xb));
#endif
            }
            for (std::int64_t vx = xa; vx <= xb; ++vx) {
              if (live && !live[vx]) continue;
              if (!inside && !star_interval && !star_passes(project(vx, vy, vz))) continue;
              visit(vx, vy, vz);
            }
          }
        continue;
      }
      // perspective, across the edge: the live cells whose footprint holds a pixel centre
      for (std::int64_t cz = c0[2]; cz < c1[2]; ++cz)
        for (std::int64_t cy = c0[1]; cy < c1[1]; ++cy)
          for (std::int64_t cx = c0[0]; cx < c1[0]; ++cx) {
            if (!cell_live(cx, cy, cz)) continue;
            int xa, xb, ya, yb;
            if (!pixel_range(cell_box(cx, cy, cz), kShaftPad, rpx, xa, xb, ya, yb)) continue;
            for (int q = 0; q < 8; ++q) visit(cx + (q & 1), cy + ((q >> 1) & 1), cz + ((q >> 2) & 1));
          }
    }
  }
  // 2. the sweep order: non-decreasing depth, ties by linear index (design §3.4; the packed
  //    key orders like the linear index)
  sweep_order(verts, ws);
}

}  // namespace parz::sweep
