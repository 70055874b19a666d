// The shaft of a rect (design §3.4): the live bricks binned under it, then the vertices of
// their live cells whose footprint meets it, each with the faces it projects, sorted into
// the sweep order.
#include <cstddef>

#include "frame_impl.hpp"

namespace parz::sweep {
namespace {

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
    return std::min(nb - 1, static_cast<std::size_t>((d - lo) * scale));  // monotone in d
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
    if (end - start > 1) std::sort(ws.sorted.begin() + static_cast<std::ptrdiff_t>(start), ws.sorted.begin() + static_cast<std::ptrdiff_t>(end));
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
    const int bx0 = std::clamp(static_cast<int>(std::floor((rect.x0 - 1.0) / kBin)), 0, bins_x - 1);
    const int bx1 = std::clamp(static_cast<int>(std::floor((rect.x1 + 1.0) / kBin)), 0, bins_x - 1);
    const int by0 = std::clamp(static_cast<int>(std::floor((rect.y0 - 1.0) / kBin)), 0, bins_y - 1);
    const int by1 = std::clamp(static_cast<int>(std::floor((rect.y1 + 1.0) / kBin)), 0, bins_y - 1);
    for (int by = by0; by <= by1; ++by)
      for (int bxi = bx0; bxi <= bx1; ++bxi) {
        const auto& bin = bins[static_cast<std::size_t>(by) * bins_x + bxi];
        cand.insert(cand.end(), bin.begin(), bin.end());
      }
    std::sort(cand.begin(), cand.end());
    cand.erase(std::unique(cand.begin(), cand.end()), cand.end());
  }
  std::int64_t lo[3] = {n[0], n[1], n[2]}, hi[3] = {-1, -1, -1};
  auto& bricks = ws.bricks;
  bricks.clear();
  for (const auto id : cand) {
    int xa, xb, ya, yb;
    if (!pixel_range(brick_box[id], kShaftPad, rpx, xa, xb, ya, yb)) continue;
    bricks.push_back(id);
    const std::int64_t b[3] = {id % nb[0], (id / nb[0]) % nb[1], id / (nb[0] * nb[1])};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], b[a] * kBrick);
      hi[a] = std::max(hi[a], std::min((b[a] + 1) * kBrick, nc[a]));  // last vertex index of the brick
    }
  }
  verts.clear();
  if (!bricks.empty()) {
    const std::int64_t ex[3] = {hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] - lo[2] + 1};
    ws.mark.assign(static_cast<std::size_t>(ex[0] * ex[1] * ex[2]), 0);
    // a vertex of the shaft, once: which of its 3 faces are projected is decided here, where
    // the walk is in memory order (in depth order the cell lookups would miss the cache)
    auto visit = [&](std::int64_t gx, std::int64_t gy, std::int64_t gz) {
      auto& m = ws.mark[static_cast<std::size_t>((gx - lo[0]) + ex[0] * ((gy - lo[1]) + ex[1] * (gz - lo[2])))];
      if (m) return;
      m = 1;
      ++k.points;
      const std::int64_t g[3] = {gx, gy, gz};
      // face_projected for its 3 faces: every vertex visited has a live cell among its 8 (a
      // vertex of a live cell, or one kept by the block map), and those 8 are the cells
      // that decide each of its faces (the block at g - 1). With skipping off, every face
      // that exists is projected. What is left is whether the face exists: it does when
      // the vertex has a cell forward along both of its in-plane axes.
      bool ahead[3];
      for (int a = 0; a < 3; ++a) ahead[a] = fwd[a] > 0 ? g[a] < nc[a] : g[a] > 0;
      const std::int64_t mask = (ahead[1] && ahead[2] ? 1 : 0) | (ahead[2] && ahead[0] ? 2 : 0) | (ahead[0] && ahead[1] ? 4 : 0);
#ifndef NDEBUG  // the sanitizer builds check the shortcut against the full rule
      for (int a = 0; a < 3; ++a) {
        const int b = (a + 1) % 3, c = (a + 2) % 3;
        assert(face_projected(a, g[a], fwd[b] > 0 ? g[b] : g[b] - 1, fwd[c] > 0 ? g[c] : g[c] - 1) == ((mask >> a) & 1));
      }
#endif
      if (!mask) return;  // swept, but it owns nothing to project
      verts.emplace_back(vdepth(gx, gy, gz), pack_vertex(g) << 3 | mask);
    };
    for (const auto id : bricks) {
      const std::int64_t b[3] = {id % nb[0], (id / nb[0]) % nb[1], id / (nb[0] * nb[1])};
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
          for (std::int64_t vy = c0[1]; vy <= c1[1]; ++vy)
            for (std::int64_t vx = c0[0]; vx <= c1[0]; ++vx) {
              if (set.skip_empty && !cls.block_active(vx - 1, vy - 1, vz - 1)) continue;
              if (!inside) {
                const auto p = project(vx, vy, vz);
                const Box2 bx{p[0] + star_offsets.x0, p[0] + star_offsets.x1, p[1] + star_offsets.y0,
                              p[1] + star_offsets.y1};
                int xa, xb, ya, yb;
                if (!pixel_range(bx, kShaftPad, rpx, xa, xb, ya, yb)) continue;
              }
              visit(vx, vy, vz);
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
