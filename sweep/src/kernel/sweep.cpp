// The sweep proper (design §3.4-§3.5): the shaft's vertices in sweep order each project the
// faces they own onto the rect; fragments are kept per pixel in the strict order (depth,
// axis, face id) and composited as soon as they are final (target-z).
#include <cstddef>

#include "frame_impl.hpp"

namespace parz::sweep {

void Frame::Impl::project(const PixelRect& rect, std::span<const Vert> verts, Image& img, std::vector<double>* exact,
                          SweepCounters& k, int ahead_y1) const {
  Workspace& ws = workspace();
  const int w = rect.width(), h = rect.height();
  // the rect's corner in locals: read through `rect`, it would be loaded again after every
  // store to a `touched` byte (which may alias anything)
  const int rx0 = rect.x0, ry0 = rect.y0;
  const Pixels rpx(rect);
  const std::size_t npix = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  if (ws.px.size() < npix) {
    ws.px.resize(npix);
    ws.rays.resize(npix);
  }
  ws.touched.assign(npix, 0);
  // the done pixels (touched == 2) also as bits, a word a row, so that a vertex whose faces
  // can reach only done pixels is passed over with a word test a row (orthographic; below).
  // A rect swept here is at most a block wide (Frame::render and the bands cut it so).
  static_assert(kBlock <= 64, "a row of a block's done pixels is one word");
  assert(w <= kBlock);
  ws.done_bits.assign(static_cast<std::size_t>(h), 0);

  if (cls.has_cells()) {
    // 3. sweep: each vertex projects the 3 faces it owns; fragments are kept per pixel in the
    //    strict order and composited as soon as they are final (target-z)
    std::size_t K = ws.K;
    if (ws.pend.size() < npix * K) ws.pend.resize(npix * K);
    // fragments held now, and the most held at once (k.peak_pending): the count only grows
    // between make_room's calls, so its peak is taken there, before they are let go, and after
    // the last vertex, rather than at every fragment
    std::uint64_t pending_now = 0;
    std::size_t done_px = 0;  // pixels done so far (touched == 2)
#ifndef NDEBUG
    // the sanitizer builds take the peak at every fragment too, and compare
    std::uint64_t peak_each = k.peak_pending;
#endif
    auto grow = [&] {  // re-lay out in place, last pixel first (its new slots lie beyond its old ones)
      const std::size_t K2 = 2 * K;
      if (ws.pend.size() < npix * K2) ws.pend.resize(npix * K2);
      for (std::size_t p = npix; p-- > 0;)
        if (ws.touched[p] && ws.px[p].count)
          std::copy_backward(ws.pend.begin() + static_cast<std::ptrdiff_t>(p * K),
                             ws.pend.begin() + static_cast<std::ptrdiff_t>(p * K + ws.px[p].count),
                             ws.pend.begin() + static_cast<std::ptrdiff_t>(p * K2 + ws.px[p].count));
      K = K2;
      ws.K = K2;
    };
    // A pixel's slots are full: composite what is final. Everything in front of the
    // arriving face's owner is: no later face can precede it. Compositing waits until a
    // pixel's slots are full, so that it runs a few fragments at a time; the order it goes in
    // is the same. True when the pixel terminated. Out of line: it is rare, and kept out of
    // the face loop's code.
    auto make_room = [&](std::size_t p, PixelState & st, double d_owner) __attribute__((noinline)) {
      k.peak_pending = std::max(k.peak_pending, pending_now);
      Frag* q = ws.pend.data() + p * K;
      std::uint32_t used = 0;
      while (used < st.count && q[used].z < d_owner && !st.done) composite(st, q[used++], ws.rays[p], k);
      if (st.done) {
        pending_now -= st.count;
        st.count = 0;
        ws.touched[p] = 2;
        const std::size_t py = p / static_cast<std::size_t>(w);
        ws.done_bits[py] |= std::uint64_t{1} << (p - py * static_cast<std::size_t>(w));
        ++done_px;
        return true;
      }
      if (used) {
        std::copy(q + used, q + st.count, q);
        st.count -= used;
        pending_now -= used;
      }
      if (st.count == K) grow();
      return false;
    };
    // one face with normal axis A, owned by vertex vi at depth d_owner, over the pixel
    // centres x in [xa, xb], y in [ya, yb] of its box
    auto project_face = [&]<int A, bool Ortho>(std::integral_constant<int, A>, std::bool_constant<Ortho>,
                                               const std::int64_t* vi, double d_owner, int xa, int xb, int ya, int yb) {
      constexpr int B = (A + 1) % 3, C = (A + 2) % 3;
      const std::int64_t jb = fwd[B] > 0 ? vi[B] : vi[B] - 1;
      const std::int64_t jc = fwd[C] > 0 ? vi[C] : vi[C] - 1;
      // Orthographic: hit()'s in-plane coordinates relative to the face's cell, estimated
      // (cross_est): a pixel whose estimate is farther than tol outside [0, 1] on either axis
      // is a miss, known without the division (27-38% of the pixels tested on the real scenes)
      // (in locals: a store to a `touched` byte may alias the members)
      [[maybe_unused]] double fb = 0, fc = 0, gyb = 0, gyc = 0, gxb = 0, gxc = 0, lob = 0, hib = 0, loc = 0, hic = 0;
      if constexpr (Ortho) {
        const CrossEstimate &eb = cross_est[A][0], &ec = cross_est[A][1];
        const double fia = static_cast<double>(vi[A]);
        fb = eb.c + eb.gi * fia - static_cast<double>(jb);
        fc = ec.c + ec.gi * fia - static_cast<double>(jc);
        gyb = eb.gy, gyc = ec.gy, gxb = eb.gx, gxc = ec.gx;
        lob = eb.lo, hib = eb.hi, loc = ec.lo, hic = ec.hi;
      }
      FaceGeom f;
      bool counted = false;  // k.faces: faces with a pixel that is not done
      bool have_f = false;   // its samples are read at its first pixel the estimate keeps
      for (int y = ya; y <= yb; ++y) {
        const std::ptrdiff_t row = static_cast<std::ptrdiff_t>(y - ry0) * w - rx0;  // pixel (x, y) is row + x
        [[maybe_unused]] double rb = 0, rc = 0;
        if constexpr (Ortho) {
          rb = fb + gyb * y;
          rc = fc + gyc * y;
        }
        for (int x = xa; x <= xb; ++x) {
          const std::size_t p = static_cast<std::size_t>(row + x);
          // touched: 0 untouched, 1 live, 2 done (early-terminated): done pixels cost one byte
          if (ws.touched[p] == 2) [[unlikely]]
            continue;
          if (!counted) {
            counted = true;
            ++k.faces;
          }
          if constexpr (Ortho) {
            const double ub = rb + gxb * x, uc = rc + gxc * x;
            if (ub < lob || ub > hib || uc < loc || uc > hic) {
#ifndef NDEBUG
              Frag miss;  // the sanitizer builds check every rejection against hit()
              assert(!hit<A>(cam.ray(x, y), face_geom<A>(vi[A], jb, jc, d_owner), miss));
#endif
              continue;
            }
          }
          if (!have_f) {
            f = face_geom<A>(vi[A], jb, jc, d_owner);
            have_f = true;
          }
          if (!ws.touched[p]) {
            ws.touched[p] = 1;
            ws.px[p] = PixelState{};
            ws.rays[p] = cam.ray(x, y);
          }
          Frag fr;
          if (!hit<A>(ws.rays[p], f, fr)) continue;
          PixelState& st = ws.px[p];
          ++k.fragments;
          if (st.count == K) [[unlikely]] {
            if (make_room(p, st, d_owner)) continue;  // the pixel terminated
          }
          Frag* q = ws.pend.data() + p * K;
          std::uint32_t m = st.count++;
          while (m > 0 && before(fr, q[m - 1])) {  // insertion from the back: arrivals are nearly sorted
            q[m] = q[m - 1];
            --m;
          }
          q[m] = fr;
          ++pending_now;
#ifndef NDEBUG
          peak_each = std::max(peak_each, pending_now);
#endif
        }
      }
    };
    // Which faces it projects was decided in the shaft walk. The pixel ranges are found here,
    // so that the faces whose box holds no pixel centre (about a third, when cells project
    // to about a pixel) cost no call. Orthographic: a fixed offset from the owner's position
    // (centre_offsets).
    // a local copy: the member would be re-read after every store to pixel state (both are
    // doubles, so the compiler must assume they may alias)
    const Box2 centre[3] = {centre_offsets[0], centre_offsets[1], centre_offsets[2]};
    // Orthographic: a vertex whose faces can reach only done pixels would insert nothing, but
    // finding that out face by face costs about what a live vertex costs (mri_head: a third of
    // its vertices; told in advance which vertices insert nothing, a frame ran 1.10x faster). So
    // once an eighth of the rect's pixels are done, each vertex is first tested as a whole:
    // the pixel centres of the union of its faces' boxes (mask_centres, by face mask; the boxes
    // are fixed offsets from its position, so the union holds each face's pixels: the same
    // rounding, monotone) are looked up in done_bits, a word a row. None, or all done: the
    // vertex is passed over. The same fragments reach the same pixels in the same order, and
    // the counters are the same (a face that reaches only done pixels counts in none of them).
    // Below an eighth it seldom passes over anything (lobster: 0.988x with it always on).
    const std::uint64_t* const done_bits = ws.done_bits.data();
    // every pixel x in [xa, xb], y in [ya, yb] (rect-relative, non-empty) is done
    auto all_done = [done_bits](int xa, int xb, int ya, int yb) {
      const std::uint64_t m = (~std::uint64_t{0} >> (63 - (xb - xa))) << xa;
      for (int y = ya; y <= yb; ++y)
        if ((done_bits[y] & m) != m) return false;
      return true;
    };
    // one loop per projection, so that each holds only its own footprint code
    auto sweep_vertices = [&]<bool Ortho>(std::bool_constant<Ortho>) {
      for (const Vert& vertex : verts) {
        const double d_owner = vertex.first;  // named copies: clang 14 cannot capture structured bindings
        const std::int64_t key = vertex.second;
        std::int64_t vi[3];
        unpack_vertex(key >> 3, vi);
        const std::array<double, 2> pv = Ortho ? project(vi[0], vi[1], vi[2]) : std::array<double, 2>{0, 0};
        if (Ortho && done_px * 8 >= npix) {
          if (done_px == npix) break;  // every pixel is done: the rest would all be passed over
          const Box2& u = mask_centres[key & 7];
          int xa, xb, ya, yb;
          if (!centre_range({pv[0] + u.x0, pv[0] + u.x1, pv[1] + u.y0, pv[1] + u.y1}, rpx, xa, xb, ya, yb) ||
              all_done(xa - rx0, xb - rx0, ya - ry0, yb - ry0)) {
#ifndef NDEBUG  // the sanitizer builds check that each face reaches only done pixels
            for (int a = 0; a < 3; ++a) {
              if (!(key >> a & 1)) continue;
              const Box2& o = centre[a];
              int fa, fb, ga, gb;
              if (!centre_range({pv[0] + o.x0, pv[0] + o.x1, pv[1] + o.y0, pv[1] + o.y1}, rpx, fa, fb, ga, gb))
                continue;
              for (int y = ga; y <= gb; ++y)
                for (int x = fa; x <= fb; ++x)
                  assert(ws.touched[static_cast<std::size_t>((y - ry0) * w + (x - rx0))] == 2);
            }
#endif
            continue;
          }
        }
        auto each = [&]<int A>(std::integral_constant<int, A> axis) {
          int xa, xb, ya, yb;
          if constexpr (Ortho) {
            const Box2& o = centre[A];
            if (!centre_range({pv[0] + o.x0, pv[0] + o.x1, pv[1] + o.y0, pv[1] + o.y1}, rpx, xa, xb, ya, yb)) return;
          } else if (!pixel_range(face_box<A>(vi), kFacePad, rpx, xa, xb, ya, yb)) {
            return;
          }
          project_face(axis, std::bool_constant<Ortho>{}, vi, d_owner, xa, xb, ya, yb);
        };
        if (key & 1) each(std::integral_constant<int, 0>{});
        if (key & 2) each(std::integral_constant<int, 1>{});
        if (key & 4) each(std::integral_constant<int, 2>{});
      }
    };
    if (cam.perspective()) sweep_vertices(std::false_type{});
    else sweep_vertices(std::true_type{});
    k.peak_pending = std::max(k.peak_pending, pending_now);
    assert(k.peak_pending == peak_each);
#ifndef NDEBUG  // done_bits mirrors the done bytes
    for (std::size_t p = 0; p < npix; ++p) {
      const std::size_t py = p / static_cast<std::size_t>(w);
      assert(((ws.done_bits[py] >> (p - py * static_cast<std::size_t>(w))) & 1) == (ws.touched[p] == 2));
    }
#endif
    for (std::size_t p = 0; p < npix; ++p) {
      if (!ws.touched[p]) continue;
      const Frag* q = ws.pend.data() + p * K;
      for (std::uint32_t m = 0; m < ws.px[p].count && !ws.px[p].done; ++m) composite(ws.px[p], q[m], ws.rays[p], k);
    }
    k.pending_capacity = npix * K;
  }
  // the caller asked for the first kPrefetchRows rows' lines (prefetch_pixels); each row
  // written asks for the row that many below, down to ahead_y1
  for (int y = 0; y < h; ++y) {
    if (const int ya = rect.y0 + y + kPrefetchRows; ya < ahead_y1) prefetch_pixels({rect.x0, ya, rect.x1, ya + 1}, img);
    for (int x = 0; x < w; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * w + x;
      if (ws.touched[p]) write_pixel(ws.px[p], img, rect.x0 + x, rect.y0 + y, exact);
      else write_pixel(PixelState{}, img, rect.x0 + x, rect.y0 + y, exact);
    }
  }
}

SweepCounters Frame::Impl::sweep(const PixelRect& rect, Image& img, std::vector<double>* exact) const {
  SweepCounters k;
  Workspace& ws = workspace();
  // the first rows' output lines asked for while the shaft is walked
  prefetch_pixels({rect.x0, rect.y0, rect.x1, std::min(rect.y1, rect.y0 + kPrefetchRows)}, img);
  build_shaft(rect, ws.verts, k);
  project(rect, ws.verts, img, exact, k, rect.y1);
  return k;
}

}  // namespace parz::sweep
