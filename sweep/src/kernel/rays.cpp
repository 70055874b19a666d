// The ray traversal (render.traversal = "rays", docs/kernel.md §4b): the sweep's
// fragments generated along each pixel's own ray. On each grid plane of axis A the ray
// crosses, at most one face can pass hit()'s half-open test, and its in-plane indices follow
// from the crossing point (the proof is in docs/kernel.md). So a pixel walks the planes of
// each axis in the order its ray meets them, which is depth order; the three streams are
// merged by before(), the strict order, and composited with the same functions as the sweep:
// the same fragments in the same order, so the same bits, with no shaft, sort or pending
// lists, and the walk stops when the pixel terminates. Empty space is jumped by the
// classification's distance to the nearest active cell (no projected face can lie closer).
#include "frame_impl.hpp"

namespace parz::sweep {

template <int A>
bool Frame::Impl::next_crossing(const Ray& r, PlaneWalk& w, Frag& out, SweepCounters& k) const {
  constexpr int B = (A + 1) % 3, C = (A + 2) % 3;
  // The walk's state and the grid's bounds in locals: a store through `w` or `k` may alias
  // this frame's int64 members, so the compiler would reload and convert them every plane.
  // The arithmetic is unchanged, expression for expression.
  const std::int64_t step = w.step, last = w.last, ncA = nc[A], ncB = nc[B], ncC = nc[C];
  const double oA = r.o[A], dA = r.d[A], spA = sp[A];
  const double oB = r.o[B], dB = r.d[B], isB = inv_sp[B], oC = r.o[C], dC = r.d[C], isC = inv_sp[C];
  const double limB = static_cast<double>(ncB) + 1, limC = static_cast<double>(ncC) + 1;
  const double fncB = static_cast<double>(ncB), fncC = static_cast<double>(ncC);
  const bool upB = fwd[B] > 0, upC = fwd[C] > 0;
  const std::uint8_t* const dist = empty_dist;
  const std::int64_t db0 = db[0], db1 = db[1];
  const double inv_rho = w.inv_rho;
  const double gb = w.gb, hb = w.hb, gc = w.gc, hc = w.hc, tol_b = w.tol_b, tol_c = w.tol_c;
  std::int64_t ia = w.ia;
  std::uint64_t faces = 0;
  bool found = false;
  for (; step != 0 && (step > 0 ? ia <= last : ia >= last); ia += step) {
    const double fia = static_cast<double>(ia);
    double t = 0, xb = 0, xc = 0;
    bool exact = false;    // t, xb, xc hold hit()'s values
    auto crossing = [&] {  // the crossing, in the arithmetic of hit()
      t = (fia * spA - oA) / dA;
      xb = (oB + t * dB) * isB;
      xc = (oC + t * dC) * isC;
      exact = true;
    };
    std::int64_t jb, jc;
    // The estimate first: farther than tol from a cell edge, its cell is hit()'s crossing's
    // (the face's half-open rules only matter on an edge), and inside the grid.
    const double pb = fia * gb + hb, pc = fia * gc + hc;
    const double eb = std::floor(pb), ec = std::floor(pc);
    // (the tests combined without branches, NaN false as before: pb or pc not finite makes
    // both differences NaN, and std::min returns its first)
    const bool clear_b = std::min(pb - eb, eb + 1 - pb) > tol_b, clear_c = std::min(pc - ec, ec + 1 - pc) > tol_c;
    if (clear_b & clear_c) {
      if (!((eb >= 0) & (eb < fncB) & (ec >= 0) & (ec < fncC))) continue;  // outside the grid on this plane
      jb = static_cast<std::int64_t>(eb);
      jc = static_cast<std::int64_t>(ec);
    } else {  // near an edge (or not finite): hit()'s arithmetic decides
      crossing();
      if (!(xb >= -1 && xb <= limB && xc >= -1 && xc <= limC)) continue;  // outside the grid on this plane (and a NaN)
      // the face whose half-open range holds the crossing: closed on the owner's side, and on
      // the far side only at the volume's boundary
      jb = static_cast<std::int64_t>(upB ? std::floor(xb) : std::ceil(xb) - 1);
      jc = static_cast<std::int64_t>(upC ? std::floor(xc) : std::ceil(xc) - 1);
      if (upB ? jb == ncB && xb == fncB : jb == -1 && xb == 0) jb = upB ? jb - 1 : 0;
      if (upC ? jc == ncC && xc == fncC : jc == -1 && xc == 0) jc = upC ? jc - 1 : 0;
      if (jb < 0 || jb >= ncB || jc < 0 || jc >= ncC) continue;
    }
    if (dist) {
      // Empty space (docs/kernel.md §4b). Every cell within d - 1 (chessboard) of this
      // crossing's cell is inactive, d = kDistanceBlock (D - 1) + 1 for its block's distance
      // D >= 1. This plane's face has its 8 cells within 1 along A and 2 in-plane of that
      // cell, so d >= 3 says it is not projected without looking. A face k planes on,
      // crossing |dx| cells away in-plane, has them within k + 1 along A and |dx| + 3
      // in-plane: the next kmax planes hold no projected face either (the half-cell margin
      // covers the crossings' rounding).
      constexpr auto kBlock = static_cast<std::uint64_t>(Classification::kDistanceBlock);
      const std::int64_t ca = std::min<std::int64_t>(ia, ncA - 1);  // ia >= 0 here
      std::int64_t blk[3];                                          // non-negative: the divisions are shifts
      blk[A] = static_cast<std::int64_t>(static_cast<std::uint64_t>(ca) / kBlock);
      blk[B] = static_cast<std::int64_t>(static_cast<std::uint64_t>(jb) / kBlock);
      blk[C] = static_cast<std::int64_t>(static_cast<std::uint64_t>(jc) / kBlock);
      const int D = dist[static_cast<std::size_t>(blk[0] + db0 * (blk[1] + db1 * blk[2]))];
      // the smallest D with d >= 3 (not projected) and with d >= 5 (below 5 no plane is jumped)
      constexpr int kPassD = 1 + static_cast<int>((2 + kBlock - 1) / kBlock);
      constexpr int kJumpD = 1 + static_cast<int>((4 + kBlock - 1) / kBlock);
      if (D >= kPassD) {
        if (D >= kJumpD) {
          const double d = static_cast<double>(kBlock) * (D - 1) + 1;
          const double kmax = std::min(d - 3, std::floor((d - 4.5) * inv_rho));
          if (kmax >= 1) ia += static_cast<std::int64_t>(kmax) * step;
        }
        continue;
      }
    }
    // ia lies in [0, n[A]) (trace() clamps the walk) and jb, jc in the grid's cells
    if (!face_projected_inside(A, ia, jb, jc)) continue;
    if (!exact) crossing();  // the fragment needs hit()'s values
    std::int64_t v[3];
    owner_of(A, ia, jb, jc, v);
    const FaceGeom f = face_geom<A>(ia, jb, jc, vdepth(v[0], v[1], v[2]));
    ++faces;
    if (hit_at<A>(f, t, xb, xc, out)) {
      found = true;
      ia += step;
      break;
    }
  }
  w.ia = ia;
  k.faces += faces;
  k.fragments += found ? 1 : 0;
  return found;
}

bool Frame::Impl::next_crossing(int a, const Ray& r, PlaneWalk& w, Frag& out, SweepCounters& k) const {
  return a == 0 ? next_crossing<0>(r, w, out, k)
                : (a == 1 ? next_crossing<1>(r, w, out, k) : next_crossing<2>(r, w, out, k));
}

void Frame::Impl::trace(const Ray& r, const std::pair<double, double>& depths, PixelState& st, SweepCounters& k) const {
  // the line's stretch inside the grid's box, as the oracle finds it, clipped to where its
  // screen bin holds live bricks (a fragment's depth is its ray parameter)
  double t0 = depths.first, t1 = depths.second;
  for (int a = 0; a < 3; ++a) {
    const double hi = static_cast<double>(nc[a]) * sp[a];
    if (r.d[a] == 0) {
      if (r.o[a] < 0 || r.o[a] > hi) return;
      continue;
    }
    double ta = -r.o[a] / r.d[a], tb = (hi - r.o[a]) / r.d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (!(t0 <= t1)) return;
  PlaneWalk w[3];
  for (int a = 0; a < 3; ++a) {
    if (r.d[a] == 0) continue;  // parallel to this axis's planes: hit() takes none of them
    // the planes met between t0 and t1, one more each side against rounding (extra planes
    // cross outside the grid, or hold faces the ray really crosses)
    const double u0 = (r.o[a] + t0 * r.d[a]) * inv_sp[a], u1 = (r.o[a] + t1 * r.d[a]) * inv_sp[a];
    const double lo = std::clamp(std::floor(std::min(u0, u1)) - 1, 0.0, static_cast<double>(n[a] - 1));
    const double hi = std::clamp(std::ceil(std::max(u0, u1)) + 1, 0.0, static_cast<double>(n[a] - 1));
    w[a].step = r.d[a] > 0 ? 1 : -1;
    w[a].ia = static_cast<std::int64_t>(r.d[a] > 0 ? lo : hi);
    w[a].last = static_cast<std::int64_t>(r.d[a] > 0 ? hi : lo);
    // planes of this axis per in-plane cell crossed (chessboard; +inf along the axis)
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    w[a].inv_rho =
        (std::abs(r.d[a]) * inv_sp[a]) / std::max(std::abs(r.d[b]) * inv_sp[b], std::abs(r.d[c]) * inv_sp[c]);
    // next_crossing()'s estimate x ~ g ia + h of hit()'s x = (o_b + t d_b) / sp_b, t = (ia sp_a
    // - o_a) / d_a. Each is a few roundings (unit u = 2^-53) of terms no larger than
    // M = ((|ia| sp_a + |o_a|) / |d_a| |d_b| + |o_b|) / sp_b over the walk's planes: hit()'s value
    // within 6u M of the real one, the estimate within 10u M (g's four roundings times ia, h's
    // five, the product and the sum). tol = 1e-12 M is over 200 times their sum; a ray whose
    // M is not finite always takes hit()'s arithmetic (the comparisons fail).
    const double inv_d = 1.0 / r.d[a];
    const double kA = sp[a] * inv_d, t0 = -r.o[a] * inv_d;
    const double reach = (std::max(std::abs(lo), std::abs(hi)) * sp[a] + std::abs(r.o[a])) * std::abs(inv_d);
    w[a].gb = kA * r.d[b] * inv_sp[b];
    w[a].hb = (r.o[b] + t0 * r.d[b]) * inv_sp[b];
    w[a].gc = kA * r.d[c] * inv_sp[c];
    w[a].hc = (r.o[c] + t0 * r.d[c]) * inv_sp[c];
    w[a].tol_b = 1e-12 * ((reach * std::abs(r.d[b]) + std::abs(r.o[b])) * inv_sp[b]);
    w[a].tol_c = 1e-12 * ((reach * std::abs(r.d[c]) + std::abs(r.o[c])) * inv_sp[c]);
  }
  for (int a = 0; a < 3; ++a) w[a].has = next_crossing(a, r, w[a], w[a].next, k);
  while (!st.done) {
    int best = -1;
    for (int a = 0; a < 3; ++a)
      if (w[a].has && (best < 0 || before(w[a].next, w[best].next))) best = a;
    if (best < 0) break;
    const Frag f = w[best].next;
    composite(st, f, r, k);
    w[best].has = next_crossing(best, r, w[best], w[best].next, k);
    // each axis's crossings come in ray order, which is the strict order: a fragment's depth
    // is its ray parameter clamped into its face's range, and planes of one axis lie whole
    // plane spacings apart along the ray, far beyond that rounding. Checked, never assumed.
    PARZ_CHECK(!w[best].has || before(f, w[best].next), "rays: an axis's crossings out of depth order");
  }
}

SweepCounters Frame::Impl::rays(const PixelRect& rect, Image& img, std::vector<double>* exact) const {
  SweepCounters k;
  k.points = static_cast<std::uint64_t>(std::llround(points_in(rect)));  // the sweep's points it stands for
  for (int y = rect.y0; y < rect.y1; ++y)
    for (int x = rect.x0; x < rect.x1; ++x) {
      PixelState st;
      if (cls.has_cells()) {
        const auto& depths = bin_depth[static_cast<std::size_t>(y / kBin) * bins_x + x / kBin];
        if (depths.first <= depths.second) trace(cam.ray(x, y), depths, st, k);
      }
      write_pixel(st, img, x, y, exact);
    }
  return k;
}

}  // namespace parz::sweep
