// Internals of the RZSweep kernel shared by its passes (not installed). Frame::Impl holds a
// frame's camera-dependent tables (bricks binned on screen, footprint offsets) and the
// per-pixel arithmetic every pass calls: the ray (Camera::ray), the face crossing (hit), the
// segment integral (integrate_segment) and the compositing step (composite). The sweep, the
// bands, the ray traversal and the oracle all call exactly these, so they agree bit for bit,
// and a pixel gets the same bits whichever rect (tile, band) renders it.
//
// Files: frame.cpp (set-up, the public Frame), shaft.cpp (which vertices a rect sweeps),
// sweep.cpp (sort order, face projection, compositing), bands.cpp (bands of one task sharing
// its shaft), oracle.cpp, reference.cpp, classification.cpp.
#pragma once
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <span>
#include <type_traits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "parz/base/error.hpp"
#include "parz/sweep/kernel.hpp"
#include "../integrate_inline.hpp"  // integrate.hpp, and its one-piece case inline

namespace parz::sweep {
namespace kernel_detail {

constexpr std::int64_t kBrick = Classification::kBrick;
constexpr int kBin = 32;  // screen bin side in pixels
constexpr int kBlock = Frame::kBlockPixels;
constexpr int kPrefetchRows = 4;    // rows of output lines asked for ahead of their writes (prefetch_pixels)
constexpr double kFacePad = 1e-3;   // pixels: conservative face footprints
constexpr double kShaftPad = 2e-3;  // pixels: cells' footprints must contain their faces'
constexpr int kCoordBits = 20;      // per axis in a packed vertex key
constexpr std::int64_t kCoordMask = (std::int64_t{1} << kCoordBits) - 1;
static_assert(kCoordMask == Frame::kMaxAxisSamples);

/// (i, j, k) as k:j:i bit fields: ordered like the linear index i + nx (j + ny k), and
/// decoded with shifts instead of divisions.
inline std::uint64_t pack_vertex(const std::int64_t* g) {
  return static_cast<std::uint64_t>(g[0] | g[1] << kCoordBits | g[2] << (2 * kCoordBits));
}
inline void unpack_vertex(std::uint64_t key, std::int64_t* g) {
  const auto v = static_cast<std::int64_t>(key);
  g[0] = v & kCoordMask;
  g[1] = (v >> kCoordBits) & kCoordMask;
  g[2] = v >> (2 * kCoordBits);
}

struct Frag {
  double z;           // view depth (clamped into [owner depth, face max depth])
  double s;           // scalar
  std::uint64_t key;  // axis << 62 | face id: the tie-breaks of the strict total order
};
inline bool before(const Frag& a, const Frag& b) { return a.z < b.z || (a.z == b.z && a.key < b.key); }

struct FaceGeom {
  int a, b, c;                // normal axis and the two in-plane axes
  std::int64_t ia, jb, jc;    // plane index along a; cell indices along b and c
  double v00, v10, v01, v11;  // samples at (jb,jc), (jb+1,jc), (jb,jc+1), (jb+1,jc+1)
  double dlo, dhi;            // clamp range of fragment depths
  bool close_b, close_c;      // the non-owner edge is the volume's boundary: closed there too
  std::uint64_t key;
};

struct PixelState {
  double C[3] = {0, 0, 0};
  double T = 1;
  Frag front{0, 0, 0};
  std::uint32_t count = 0;
  bool has_front = false;
  bool done = false;
};

struct Box2 {
  double x0, x1, y0, y1;
};

/// A swept vertex: its depth (the sort key) and its packed index << 3 | the faces it projects.
using Vert = std::pair<double, std::int64_t>;

/// Pixel rows [y0, y1] (inclusive) a vertex's faces can reach; y0 > y1 when none.
struct RowSpan {
  int y0, y1;
};

/// Scratch memory of one rendering thread, reused rect after rect so that a frame of many
/// tiles does not pay for allocation and page faults per tile. Pixel state is initialised
/// lazily, on the first fragment a pixel receives.
struct Workspace {
  std::vector<PixelState> px;
  std::vector<Ray> rays;
  std::vector<std::uint8_t> touched;
  std::vector<Frag> pend;
  std::vector<std::pair<double, std::int64_t>> verts, sorted;
  std::vector<std::uint32_t> bucket;
  std::vector<std::uint64_t> mark;        // the shaft walk's visited vertices, a bit each (shaft.cpp)
  std::vector<std::uint32_t> owner_slot;  // their words, by owning brick
  std::vector<std::uint32_t> cand, bricks;
  std::vector<std::uint64_t> done_bits;  // the sweep's done pixels (touched == 2): a word a row, a bit a pixel
  // Fragment slots per pixel; grows when a pixel needs more, and stays. A pixel composites
  // when its slots are full, so K sets how often it stops to (16: docs/results.md, fragment
  // slots). The slots a pixel does not fill are never touched.
  std::size_t K = 16;
};
inline Workspace& workspace() {
  thread_local Workspace ws;
  return ws;
}

/// One axis's grid planes along a ray (rays.cpp): the next plane to look at and the last.
struct PlaneWalk {
  std::int64_t ia = 0, last = 0, step = 0;  // step 0: the ray never crosses this axis's planes
  double inv_rho = 0;                       // planes per in-plane cell crossed (chessboard)
  // A cheap estimate of a plane's in-plane crossing, x ~ g ia + h along b and c, within tol of
  // hit()'s value (rays.cpp): where it is farther than tol from a cell edge, it names the same
  // cell, and a crossing that projects no face needs neither hit()'s division nor its value.
  double gb = 0, hb = 0, gc = 0, hc = 0, tol_b = 0, tol_c = 0;
  bool has = false;  // `next` holds this axis's next fragment
  Frag next{0, 0, 0};
};

/// A pixel-centre bound as a row index: the first row at or after it (up = false) or the last
/// at or before it, saturated; NaN reaches no row.
inline int to_row(double c, bool up) {
  constexpr double kFar = 1 << 30;
  if (!(c == c)) return up ? -(1 << 30) : 1 << 30;
  return static_cast<int>(std::clamp(up ? std::floor(c) : std::ceil(c), -kFar, kFar));
}

/// The rect must lie inside the image, which must have the camera's size.
inline void check_rect(const PixelRect& r, const Image& img, const Camera& cam) {
  PARZ_CHECK(img.width == cam.width() && img.height == cam.height(),
             "image is " + std::to_string(img.width) + "x" + std::to_string(img.height) + ", the camera renders " +
                 std::to_string(cam.width()) + "x" + std::to_string(cam.height()));
  PARZ_CHECK(r.x0 >= 0 && r.y0 >= 0 && r.x1 <= img.width && r.y1 <= img.height && r.x0 <= r.x1 && r.y0 <= r.y1,
             "rect outside the image");
}

}  // namespace kernel_detail

using namespace kernel_detail;  // internal header: the kernel's own files only

struct Frame::Impl {
  const Volume& vol;
  const TransferFunction& tf;
  const Classification& cls;
  const Camera& cam;
  RenderSettings set;
  /// The transfer function is grey and segments are one linear piece: pixels composite one
  /// colour channel (composite, write_pixel). Same bits as three.
  bool grey;
  std::int64_t n[3], nc[3];
  double sp[3];
  int fwd[3];  // forward direction along each axis (sign of the depth gradient, +1 at 0)
  std::int64_t nb[3];
  std::vector<std::uint8_t> brick_live;
  std::vector<Box2> brick_box;
  int bins_x = 0, bins_y = 0;
  std::vector<std::vector<std::uint32_t>> bins;
  Box2 cell_offsets{0, 0, 0, 0};  // orthographic: footprint of a cell relative to its min corner
  Box2 star_offsets{0, 0, 0, 0};  // orthographic: footprint of a vertex's 8 cells relative to it
  Box2 owner_offsets[3]{};        // orthographic: footprint of a face relative to its owner vertex
  Box2 centre_offsets[3]{};       // orthographic: owner_offsets padded by kFacePad, minus half a pixel
  /// Orthographic: the union of centre_offsets over the faces of each face mask (a vertex's
  /// key & 7; mask 0 is empty, lower bounds above upper). The bands read its rows (row_span),
  /// the sweep its whole box (a vertex passed over behind done pixels).
  Box2 mask_centres[8]{};
  /// Orthographic: project()'s products for the screen row, fi * aff[0][1], fj * aff[1][1] and
  /// fk * aff[2][1] by vertex index (ortho_row reads them instead of multiplying).
  std::vector<double> row_terms[3];
  /// Orthographic: hit()'s in-plane crossing coordinate along axis B (j = 0) or C (j = 1) of a
  /// face with normal axis A, as an affine estimate in the pixel (x, y) and the plane index:
  /// c + gx x + gy y + gi ia, within tol of hit()'s value for every pixel and plane of the
  /// frame (crossing_estimate). The sweep's face loop rejects a pixel whose estimate less the
  /// face's cell index lies outside [lo, hi] without hit()'s division (a miss certain).
  struct CrossEstimate {
    double c = 0, gx = 0, gy = 0, gi = 0;
    // [lo, hi] = [-tol, 1 + tol]; infinite: never rejects
    double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  };
  CrossEstimate cross_est[3][2];
  double inv_sp[3];
  double depth_span[3];                     // upper bound of a face's depth extent beyond its owner
  double aff0[2] = {0, 0}, aff[3][2] = {};  // orthographic: screen position is affine in (i, j, k)

  Impl(const Classification& c, const Camera& camera, const RenderSettings& s)
      : vol(c.volume()),
        tf(c.transfer_function()),
        cls(c),
        cam(camera),
        set(s),
        grey(tf.grey() && s.segment_samples <= 1) {
    for (int a = 0; a < 3; ++a) {
      n[a] = vol.dims[a];
      nc[a] = c.cells()[a];
      sp[a] = vol.spacing[a];
      fwd[a] = cam.dop()[a] >= 0 ? 1 : -1;
      nb[a] = (nc[a] + kBrick - 1) / kBrick;
      inv_sp[a] = 1.0 / sp[a];
      if (n[a] > kCoordMask)
        throw InputError("volume has " + std::to_string(n[a]) + " samples along axis " + std::to_string(a) +
                         "; the kernel handles at most " + std::to_string(kCoordMask) + " per axis");
    }
    for (int a = 0; a < 3; ++a) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      const double e = std::abs(cam.dop()[b]) * sp[b] + std::abs(cam.dop()[c]) * sp[c];
      depth_span[a] = e * (1 + 1e-9) + 1e-12;  // a bound: it only caps clamping
    }
    if (!cls.has_cells()) return;
    if (!cam.perspective()) {
      const auto o = cam.project(position(0, 0, 0));
      aff0[0] = o[0];
      aff0[1] = o[1];
      for (int a = 0; a < 3; ++a) {
        std::int64_t e[3] = {0, 0, 0};
        e[a] = 1;
        const auto p = cam.project(position(e[0], e[1], e[2]));
        aff[a][0] = p[0] - o[0];
        aff[a][1] = p[1] - o[1];
      }
      for (int a = 0; a < 3; ++a) {
        row_terms[a].resize(static_cast<std::size_t>(n[a]));
        for (std::int64_t i = 0; i < n[a]; ++i)
          row_terms[a][static_cast<std::size_t>(i)] = static_cast<double>(i) * aff[a][1];
      }
      const auto p0 = project(0, 0, 0);
      cell_offsets = {0, 0, 0, 0};
      for (int q = 1; q < 8; ++q) {
        const auto p = project(q & 1, (q >> 1) & 1, (q >> 2) & 1);
        cell_offsets.x0 = std::min(cell_offsets.x0, p[0] - p0[0]);
        cell_offsets.x1 = std::max(cell_offsets.x1, p[0] - p0[0]);
        cell_offsets.y0 = std::min(cell_offsets.y0, p[1] - p0[1]);
        cell_offsets.y1 = std::max(cell_offsets.y1, p[1] - p0[1]);
      }
      star_offsets = cell_offsets;
      for (int q = 1; q < 8; ++q) {  // the cell whose min corner is the vertex minus q's bits
        const auto p = project(-(q & 1), -((q >> 1) & 1), -((q >> 2) & 1));
        star_offsets = {std::min(star_offsets.x0, p[0] - p0[0] + cell_offsets.x0),
                        std::max(star_offsets.x1, p[0] - p0[0] + cell_offsets.x1),
                        std::min(star_offsets.y0, p[1] - p0[1] + cell_offsets.y0),
                        std::max(star_offsets.y1, p[1] - p0[1] + cell_offsets.y1)};
      }
      // a face extends from its owner one step forward along b and c
      for (int a = 0; a < 3; ++a) {
        const int b = (a + 1) % 3, c = (a + 2) % 3;
        Box2& o = owner_offsets[a];
        o = {0, 0, 0, 0};
        for (int q = 1; q < 4; ++q) {
          const double x = (q & 1 ? fwd[b] * aff[b][0] : 0.0) + (q & 2 ? fwd[c] * aff[c][0] : 0.0);
          const double y = (q & 1 ? fwd[b] * aff[b][1] : 0.0) + (q & 2 ? fwd[c] * aff[c][1] : 0.0);
          o = {std::min(o.x0, x), std::max(o.x1, x), std::min(o.y0, y), std::max(o.y1, y)};
        }
        // the pixel-centre test of sweep.cpp and row_span, with the padding and the half pixel
        // folded in (rounding of about 1e-13 px, far inside kFacePad)
        centre_offsets[a] = {o.x0 - kFacePad - 0.5, o.x1 + kFacePad - 0.5, o.y0 - kFacePad - 0.5,
                             o.y1 + kFacePad - 0.5};
      }
      for (int a = 0; a < 3; ++a) crossing_estimate(a);
      for (int m = 0; m < 8; ++m) {
        constexpr double inf = std::numeric_limits<double>::infinity();
        Box2& u = mask_centres[m];
        u = {inf, -inf, inf, -inf};
        for (int a = 0; a < 3; ++a)
          if (m >> a & 1)
            u = {std::min(u.x0, centre_offsets[a].x0), std::max(u.x1, centre_offsets[a].x1),
                 std::min(u.y0, centre_offsets[a].y0), std::max(u.y1, centre_offsets[a].y1)};
      }
    }
    const std::size_t nbricks = static_cast<std::size_t>(nb[0] * nb[1] * nb[2]);
    brick_live.assign(nbricks, 0);
    brick_box.resize(nbricks);
    for (std::int64_t bk = 0; bk < nb[2]; ++bk)
      for (std::int64_t bj = 0; bj < nb[1]; ++bj)
        for (std::int64_t bi = 0; bi < nb[0]; ++bi) {
          const std::size_t id = static_cast<std::size_t>(bi + nb[0] * (bj + nb[1] * bk));
          const std::int64_t lo[3] = {bi * kBrick, bj * kBrick, bk * kBrick};
          const std::int64_t hi[3] = {std::min(lo[0] + kBrick, nc[0]), std::min(lo[1] + kBrick, nc[1]),
                                      std::min(lo[2] + kBrick, nc[2])};
          brick_live[id] = !set.skip_empty || cls.brick_active(id);
          Box2 bx{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                  std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
          for (int q = 0; q < 8; ++q) {
            const auto p = project(q & 1 ? hi[0] : lo[0], q & 2 ? hi[1] : lo[1], q & 4 ? hi[2] : lo[2]);
            bx = {std::min(bx.x0, p[0]), std::max(bx.x1, p[0]), std::min(bx.y0, p[1]), std::max(bx.y1, p[1])};
          }
          brick_box[id] = {bx.x0 - 1, bx.x1 + 1, bx.y0 - 1, bx.y1 + 1};  // generous: a bound, not an answer
        }
    if (set.traversal == Traversal::rays && set.skip_empty) {
      empty_dist = cls.empty_distance().data();
      for (int e = 0; e < 3; ++e) db[e] = (nc[e] + Classification::kDistanceBlock - 1) / Classification::kDistanceBlock;
    }
    if (set.traversal == Traversal::rays) {
      // Per 32-pixel screen bin, the depths where a projected face can be: a projected face
      // touches a live cell, so it lies in a live brick grown by one cell each side. The
      // rays clip their walk to their bin's range (and skip bins with none).
      bins_x = (cam.width() + kBin - 1) / kBin;
      bins_y = (cam.height() + kBin - 1) / kBin;
      bin_depth.assign(static_cast<std::size_t>(bins_x) * static_cast<std::size_t>(bins_y),
                       {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()});
      for (std::int64_t bk = 0; bk < nb[2]; ++bk)
        for (std::int64_t bj = 0; bj < nb[1]; ++bj)
          for (std::int64_t bi = 0; bi < nb[0]; ++bi) {
            if (!brick_live[static_cast<std::size_t>(bi + nb[0] * (bj + nb[1] * bk))]) continue;
            const std::int64_t lo[3] = {bi * kBrick - 1, bj * kBrick - 1, bk * kBrick - 1};
            const std::int64_t hi[3] = {std::min((bi + 1) * kBrick, nc[0]) + 1, std::min((bj + 1) * kBrick, nc[1]) + 1,
                                        std::min((bk + 1) * kBrick, nc[2]) + 1};
            Box2 bx{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                    std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
            double d0 = std::numeric_limits<double>::infinity(), d1 = -d0;
            for (int q = 0; q < 8; ++q) {
              const std::int64_t c[3] = {q & 1 ? hi[0] : lo[0], q & 2 ? hi[1] : lo[1], q & 4 ? hi[2] : lo[2]};
              const auto p = project(c[0], c[1], c[2]);
              bx = {std::min(bx.x0, p[0]), std::max(bx.x1, p[0]), std::min(bx.y0, p[1]), std::max(bx.y1, p[1])};
              const double d = vdepth(c[0], c[1], c[2]);
              d0 = std::min(d0, d);
              d1 = std::max(d1, d);
            }
            const double pad = 1e-9 * (1 + std::max(std::abs(d0), std::abs(d1)));  // rounding of the corners' depths
            d0 -= pad;
            d1 += pad;
            if (!(bx.x1 >= -1 && bx.y1 >= -1 && bx.x0 <= cam.width() + 1 && bx.y0 <= cam.height() + 1)) continue;
            int x0, x1, y0, y1;
            bin_range({bx.x0 - 1, bx.x1 + 1, bx.y0 - 1, bx.y1 + 1}, x0, x1, y0, y1);
            for (int y = y0; y <= y1; ++y)
              for (int x = x0; x <= x1; ++x) {
                auto& r = bin_depth[static_cast<std::size_t>(y) * bins_x + x];
                r = {std::min(r.first, d0), std::max(r.second, d1)};
              }
          }
      return;  // the rays need no brick lists
    }
    bins_x = (cam.width() + kBin - 1) / kBin;
    bins_y = (cam.height() + kBin - 1) / kBin;
    bins.resize(static_cast<std::size_t>(bins_x) * static_cast<std::size_t>(bins_y));
    for (std::size_t id = 0; id < nbricks; ++id) {
      if (!brick_live[id]) continue;
      const Box2& bx = brick_box[id];
      if (bx.x1 < 0 || bx.y1 < 0 || bx.x0 > cam.width() || bx.y0 > cam.height()) continue;
      int x0, x1, y0, y1;
      bin_range(bx, x0, x1, y0, y1);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x)
          bins[static_cast<std::size_t>(y) * bins_x + x].push_back(static_cast<std::uint32_t>(id));
    }
  }

  /// cross_est[a] from hit()'s values at three corners of the screen and the last plane. The
  /// ideal crossing is affine in (x, y, ia): the origin is affine in the pixel and the
  /// direction fixed. hit()'s value lies within a few roundings (unit u = 2^-53) of terms no
  /// larger than M = ((n_a sp_a + |o_a|) / |d_a| |d_b| + |o_b|) / sp_b, |o| its largest over the
  /// screen's corners (o is affine in the pixel, so the corners bound it); so do the corner
  /// values, and the estimate, whose slopes are corner differences over the screen's size and
  /// whose sum's terms are bounded by E. tol = 1e-9 (M + E) is over 10^5 times their sum. A
  /// view along the planes (d_a = 0, where hit() takes none) or any value not finite leaves
  /// the bounds infinite: nothing rejected.
  void crossing_estimate(int a) {
    const int W = cam.width(), H = cam.height();
    if (cam.dop()[a] == 0 || W < 1 || H < 1) return;
    const std::int64_t last = n[a] - 1;
    auto at = [&](int x, int y, std::int64_t ia) {  // hit()'s in-plane coordinates at pixel (x, y)
      const Ray r = cam.ray(x, y);
      double t, xb, xc;
      if (a == 0) crossing<0>(r, ia, t, xb, xc);
      else if (a == 1) crossing<1>(r, ia, t, xb, xc);
      else crossing<2>(r, ia, t, xb, xc);
      return std::array<double, 2>{xb, xc};
    };
    const auto p00 = at(0, 0, 0), px = at(W - 1, 0, 0), py = at(0, H - 1, 0), pi = at(0, 0, last);
    double omax[3] = {0, 0, 0};
    for (const auto& [x, y] : {std::pair{0, 0}, std::pair{W - 1, 0}, std::pair{0, H - 1}, std::pair{W - 1, H - 1}}) {
      const Ray r = cam.ray(x, y);
      for (int e = 0; e < 3; ++e) omax[e] = std::max(omax[e], std::abs(r.o[e]));
    }
    const Vec3& d = cam.dop();
    for (int j = 0; j < 2; ++j) {
      const int b = (a + 1 + j) % 3;
      CrossEstimate e;
      e.c = p00[j];
      e.gx = W > 1 ? (px[j] - p00[j]) / (W - 1) : 0.0;
      e.gy = H > 1 ? (py[j] - p00[j]) / (H - 1) : 0.0;
      e.gi = last > 0 ? (pi[j] - p00[j]) / static_cast<double>(last) : 0.0;
      const double m =
          ((static_cast<double>(n[a]) * sp[a] + omax[a]) / std::abs(d[a]) * std::abs(d[b]) + omax[b]) * inv_sp[b];
      const double terms = std::abs(e.c) + std::abs(e.gx) * W + std::abs(e.gy) * H +
                           std::abs(e.gi) * static_cast<double>(n[a]) + static_cast<double>(nc[b]) + 1;
      const double tol = 1e-9 * (m + terms);
      if (!std::isfinite(e.c) || !std::isfinite(e.gx) || !std::isfinite(e.gy) || !std::isfinite(e.gi) ||
          !std::isfinite(tol))
        continue;  // this axis's estimate stays unused: it never rejects
      e.lo = -tol;
      e.hi = 1 + tol;
      cross_est[a][j] = e;
    }
  }

  /// The screen bins a box covers (clamped to the image's), for the sweep's brick lists and
  /// the rays' depth ranges alike.
  void bin_range(const Box2& bx, int& x0, int& x1, int& y0, int& y1) const {
    x0 = std::clamp(static_cast<int>(std::floor(bx.x0 / kBin)), 0, bins_x - 1);
    x1 = std::clamp(static_cast<int>(std::floor(bx.x1 / kBin)), 0, bins_x - 1);
    y0 = std::clamp(static_cast<int>(std::floor(bx.y0 / kBin)), 0, bins_y - 1);
    y1 = std::clamp(static_cast<int>(std::floor(bx.y1 / kBin)), 0, bins_y - 1);
  }

  // --- per-vertex helpers (the same arithmetic everywhere) -----------------------------
  Vec3 position(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return {static_cast<double>(i) * sp[0], static_cast<double>(j) * sp[1], static_cast<double>(k) * sp[2]};
  }
  double vdepth(std::int64_t i, std::int64_t j, std::int64_t k) const { return cam.depth(position(i, j, k)); }
  /// Screen position of a vertex (for footprints and bins only: they are padded bounds, so
  /// the affine shortcut of orthographic views needs no bit-exactness).
  std::array<double, 2> project(std::int64_t i, std::int64_t j, std::int64_t k) const {
    if (cam.perspective()) return cam.project(position(i, j, k));
    const double fi = static_cast<double>(i), fj = static_cast<double>(j), fk = static_cast<double>(k);
    return {aff0[0] + fi * aff[0][0] + fj * aff[1][0] + fk * aff[2][0],
            aff0[1] + fi * aff[0][1] + fj * aff[1][1] + fk * aff[2][1]};
  }
  double value(const std::int64_t* v) const {
    return vol.samples[static_cast<std::size_t>(v[0] + n[0] * (v[1] + n[1] * v[2]))];
  }

  bool cell_live(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return set.skip_empty ? cls.active(i, j, k) : true;
  }

  /// Face with normal axis a at plane ia spanning cells (jb, jc): does it exist, and is it
  /// projected? A face's range is closed on its owner's side (see hit), so a ray crossing at
  /// an owner-side edge or corner can enter or leave any of the 8 cells around that edge:
  /// the face is projected when one of them is live (skipping off: when it bounds a cell).
  /// Those 8 cells all contain the face's owner, so the shaft (vertices of live cells) holds it.
  bool face_projected(int a, std::int64_t ia, std::int64_t jb, std::int64_t jc) const {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    if (jb < 0 || jb >= nc[b] || jc < 0 || jc >= nc[c] || ia < 0 || ia >= n[a]) return false;
    return face_projected_inside(a, ia, jb, jc);
  }
  /// face_projected() for a face known to lie in the grid: 0 <= ia < n[a], 0 <= jb < nc[b]
  /// and 0 <= jc < nc[c].
  bool face_projected_inside(int a, std::int64_t ia, std::int64_t jb, std::int64_t jc) const {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    if (!set.skip_empty) return (ia - 1 >= 0 && ia - 1 < nc[a]) || ia < nc[a];
    std::int64_t m[3];
    m[a] = ia - 1;
    m[b] = fwd[b] > 0 ? jb - 1 : jb;
    m[c] = fwd[c] > 0 ? jc - 1 : jc;
    return cls.block_active(m[0], m[1], m[2]);
  }

  /// The owner of a face: its corner at the start of the forward direction along b and c.
  void owner_of(int a, std::int64_t ia, std::int64_t jb, std::int64_t jc, std::int64_t* v) const {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    v[a] = ia;
    v[b] = fwd[b] > 0 ? jb : jb + 1;
    v[c] = fwd[c] > 0 ? jc : jc + 1;
  }

  /// Geometry of a face with normal axis A; `d_owner` must be vdepth() of its owner (the sweep
  /// passes the sort key). The axis is a template parameter so that the sweep's per-face code
  /// indexes its arrays with constants; the oracle dispatches at run time to the same code.
  template <int A>
  FaceGeom face_geom(std::int64_t ia, std::int64_t jb, std::int64_t jc, double d_owner) const {
    constexpr int B = (A + 1) % 3, C = (A + 2) % 3;
    FaceGeom f;
    f.a = A;
    f.b = B;
    f.c = C;
    f.ia = ia;
    f.jb = jb;
    f.jc = jc;
    const std::int64_t stride[3] = {1, n[0], n[0] * n[1]};
    const std::int64_t sb = stride[B], sc = stride[C];
    const std::int64_t base = ia * stride[A] + jb * sb + jc * sc;
    const float* smp = vol.samples.data() + base;
    f.v00 = smp[0];
    f.v10 = smp[sb];
    f.v01 = smp[sc];
    f.v11 = smp[sb + sc];
    // fragments never lie in front of the owner; the far clamp is only a bound
    f.dlo = d_owner;
    f.dhi = d_owner + depth_span[A];
    // the non-owner end is closed where it is the volume's boundary
    f.close_b = fwd[B] > 0 ? jb + 1 == nc[B] : jb == 0;
    f.close_c = fwd[C] > 0 ? jc + 1 == nc[C] : jc == 0;
    f.key = (static_cast<std::uint64_t>(A) << 62) | static_cast<std::uint64_t>(base);
    return f;
  }
  FaceGeom face_geom(int a, std::int64_t ia, std::int64_t jb, std::int64_t jc) const {
    std::int64_t v[3];
    owner_of(a, ia, jb, jc, v);
    const double d = vdepth(v[0], v[1], v[2]);
    return a == 0 ? face_geom<0>(ia, jb, jc, d) : (a == 1 ? face_geom<1>(ia, jb, jc, d) : face_geom<2>(ia, jb, jc, d));
  }

  /// The crossing of a pixel's ray with a face (half-open cell range, closed at the volume's
  /// upper boundary), its depth clamped into the face's range and its scalar bilinear.
  template <int A>
  bool hit(const Ray& r, const FaceGeom& f, Frag& out) const {
    if (r.d[A] == 0) return false;  // ray parallel to the face
    double t, xb, xc;
    crossing<A>(r, f.ia, t, xb, xc);
    return hit_at<A>(f, t, xb, xc, out);
  }
  /// hit()'s crossing of a ray with plane ia of axis A (d[A] != 0): the ray's parameter t and
  /// the in-plane grid coordinates xb, xc. The estimate's fit (crossing_estimate) uses it too.
  template <int A>
  void crossing(const Ray& r, std::int64_t ia, double& t, double& xb, double& xc) const {
    constexpr int B = (A + 1) % 3, C = (A + 2) % 3;
    t = (static_cast<double>(ia) * sp[A] - r.o[A]) / r.d[A];
    xb = (r.o[B] + t * r.d[B]) * inv_sp[B];
    xc = (r.o[C] + t * r.d[C]) * inv_sp[C];
  }
  /// hit() past its crossing: `t` is the ray's parameter at the face's plane and xb, xc the
  /// crossing's in-plane grid coordinates, computed with hit()'s expressions (the ray
  /// traversal has them already; the module has no fp contraction, so the bits are hit()'s).
  template <int A>
  bool hit_at(const FaceGeom& f, double t, double xb, double xc, Frag& out) const {
    constexpr int B = (A + 1) % 3, C = (A + 2) % 3;
    const double ub = xb - static_cast<double>(f.jb);
    const double uc = xc - static_cast<double>(f.jc);
    // closed on the owner's side, open on the other, except at the volume's boundary
    if (fwd[B] > 0 ? !(ub >= 0 && (ub < 1 || (f.close_b && ub == 1)))
                   : !(ub <= 1 && (ub > 0 || (f.close_b && ub == 0))))
      return false;
    if (fwd[C] > 0 ? !(uc >= 0 && (uc < 1 || (f.close_c && uc == 1)))
                   : !(uc <= 1 && (uc > 0 || (f.close_c && uc == 0))))
      return false;
    out.s = (1 - ub) * (1 - uc) * f.v00 + ub * (1 - uc) * f.v10 + (1 - ub) * uc * f.v01 + ub * uc * f.v11;
    out.z = std::clamp(t, f.dlo, f.dhi);
    out.key = f.key;
    return true;
  }
  bool hit(const Ray& r, const FaceGeom& f, Frag& out) const {
    return f.a == 0 ? hit<0>(r, f, out) : (f.a == 1 ? hit<1>(r, f, out) : hit<2>(r, f, out));
  }

  /// render.segment_samples = n > 1: the trilinear field of `cell` sampled at n - 1 equally
  /// spaced depths inside the segment from the front fragment to `f`, and the n pieces between
  /// consecutive samples integrated as linear pieces, front to back. Along a ray the trilinear
  /// field is a cubic; the pieces converge to it as n grows (design §3.5's linear segment is
  /// n = 1). Per pixel and in fragment order, so every traversal and tiling gives the same bits.
  /// Returns the last piece's colour (for render.termination_fill).
  SegmentColor composite_sampled(PixelState& px, const Frag& f, const Ray& r, const std::int64_t* cell,
                                 double dz) const {
    const int ns = set.segment_samples;
    const std::int64_t sx = 1, sy = n[0], sz = n[0] * n[1];
    const float* c0 = vol.samples.data() + (cell[0] * sx + cell[1] * sy + cell[2] * sz);
    const double v[8] = {c0[0], c0[sx], c0[sy], c0[sx + sy], c0[sz], c0[sx + sz], c0[sy + sz], c0[sx + sy + sz]};
    const double piece = dz / ns * r.d_length;
    double s_prev = px.front.s;
    SegmentColor sc{};
    for (int q = 1; q <= ns; ++q) {
      double s_next = f.s;
      if (q < ns) {
        const double t = px.front.z + dz * (static_cast<double>(q) / ns);
        double u[3];
        for (int a = 0; a < 3; ++a)
          u[a] = std::clamp((r.o[a] + t * r.d[a]) * inv_sp[a] - static_cast<double>(cell[a]), 0.0, 1.0);
        const double x00 = v[0] + u[0] * (v[1] - v[0]), x10 = v[2] + u[0] * (v[3] - v[2]);
        const double x01 = v[4] + u[0] * (v[5] - v[4]), x11 = v[6] + u[0] * (v[7] - v[6]);
        const double y0 = x00 + u[1] * (x10 - x00), y1 = x01 + u[1] * (x11 - x01);
        s_next = y0 + u[2] * (y1 - y0);
      }
      sc = detail::integrate_segment_inline(tf, s_prev, s_next, piece);
      for (int c = 0; c < 3; ++c) px.C[c] += px.T * sc.rgb[c];
      px.T *= sc.zeta;
      s_prev = s_next;
    }
    return sc;
  }

  /// render.termination_fill: the transmittance left at early termination takes the colour
  /// the stopping segment emits per unit of opacity, rgb / (1 - zeta), a weighted mean of the
  /// transfer function's colour along it (so within its range), and the pixel becomes opaque.
  static void fill_remainder(PixelState& px, const SegmentColor& last) {
    const double a = 1 - last.zeta;
    if (a > 0)
      for (int c = 0; c < 3; ++c) px.C[c] += px.T * (last.rgb[c] / a);
    px.T = 0;
  }

  /// Composite the segment from the pixel's front fragment to `f`, then make `f` the front.
  void composite(PixelState& px, const Frag& f, const Ray& r, SweepCounters& k) const {
    if (px.has_front) {
      const double dz = f.z - px.front.z;
      if (dz > 0) {
        const double tm = 0.5 * (px.front.z + f.z);
        std::int64_t cell[3];
        for (int a = 0; a < 3; ++a) {
          // a midpoint on a grid plane belongs to the cell on the owner's side, as face hits do
          const double x = (r.o[a] + tm * r.d[a]) * inv_sp[a];
          const double u = fwd[a] > 0 ? std::floor(x) : std::ceil(x) - 1;
          cell[a] = std::clamp(static_cast<std::int64_t>(u), std::int64_t{0}, nc[a] - 1);
        }
        if (cls.active(cell[0], cell[1], cell[2])) {
          // one linear piece stays its own path: folding it into composite_sampled's loop
          // (same bits) cost 2-3% of a frame on lobster and cthead (A/B, one pinned core)
          SegmentColor last;
          if (grey) {
            // one channel: C[0]'s bits are those the three-channel path gives every channel
            // (write_pixel copies it to the others)
            const SegmentColour<1> sc = detail::integrate_segment_inline<1>(tf, px.front.s, f.s, dz * r.d_length);
            px.C[0] += px.T * sc.rgb[0];
            px.T *= sc.zeta;
          } else if (set.segment_samples <= 1) {
            const SegmentColor sc = detail::integrate_segment_inline(tf, px.front.s, f.s, dz * r.d_length);
            for (int c = 0; c < 3; ++c) px.C[c] += px.T * sc.rgb[c];
            px.T *= sc.zeta;
          } else {
            last = composite_sampled(px, f, r, cell, dz);
          }
          ++k.segments;
          if (px.T < set.early_termination) {
            // the one-sample segment's colour is computed again, by the same code, rather than
            // kept: kept live past its branch, or tested per segment, it cost 1.3% more
            // instructions per frame (lobster, rays), for a branch taken once per pixel
            if (set.termination_fill)
              fill_remainder(px, set.segment_samples <= 1
                                     ? detail::integrate_segment_inline(tf, px.front.s, f.s, dz * r.d_length)
                                     : last);
            px.done = true;
            ++k.early_terminated;
          }
        }
      }
    }
    px.front = f;
    px.has_front = true;
  }

  void write_pixel(const PixelState& px, Image& img, int x, int y, std::vector<double>* exact = nullptr) const {
    // the grey path composites channel 0 alone (render.termination_fill may have written the
    // other two: the same value)
    const double C[3] = {px.C[0], grey ? px.C[0] : px.C[1], grey ? px.C[0] : px.C[2]};
    if (exact) {
      double* e = exact->data() + (static_cast<std::size_t>(y) * img.width + x) * 4;
      e[0] = C[0];
      e[1] = C[1];
      e[2] = C[2];
      e[3] = 1 - px.T;
    }
    float* o = img.pixel(x, y);
    o[0] = static_cast<float>(C[0]);
    o[1] = static_cast<float>(C[1]);
    o[2] = static_cast<float>(C[2]);
    o[3] = static_cast<float>(1 - px.T);
  }

  /// Perspective: screen box of the face with normal axis A owned by vertex `vi`, from its 4
  /// projected corners. (Orthographic views use fixed offsets from the owner; see the sweep.)
  template <int A>
  Box2 face_box(const std::int64_t* vi) const {
    constexpr int B = (A + 1) % 3, C = (A + 2) % 3;
    const std::int64_t jb = fwd[B] > 0 ? vi[B] : vi[B] - 1, jc = fwd[C] > 0 ? vi[C] : vi[C] - 1;
    std::int64_t v[3];
    v[A] = vi[A];
    Box2 bx{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
            std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    for (int q = 0; q < 4; ++q) {
      v[B] = jb + (q & 1);
      v[C] = jc + (q >> 1);
      const auto p = project(v[0], v[1], v[2]);
      bx = {std::min(bx.x0, p[0]), std::max(bx.x1, p[0]), std::min(bx.y0, p[1]), std::max(bx.y1, p[1])};
    }
    return bx;
  }

  /// Perspective: screen box of a cell from its 8 projected corners. (Orthographic views walk
  /// vertices against star_offsets instead; see the sweep.)
  Box2 cell_box(std::int64_t i, std::int64_t j, std::int64_t k) const {
    Box2 bx{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
            std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    for (int q = 0; q < 8; ++q) {
      const auto p = project(i + (q & 1), j + ((q >> 1) & 1), k + ((q >> 2) & 1));
      bx = {std::min(bx.x0, p[0]), std::max(bx.x1, p[0]), std::min(bx.y0, p[1]), std::max(bx.y1, p[1])};
    }
    return bx;
  }

  /// A rect's pixels as an inclusive index range, in doubles for pixel_range.
  struct Pixels {
    double x0, x1, y0, y1;
    explicit Pixels(const PixelRect& r) : x0(r.x0), x1(r.x1 - 1), y0(r.y0), y1(r.y1 - 1) {}
  };
  /// Pixel-centre range of a footprint inside the rect: x in [xa, xb], y in [ya, yb]; false
  /// when the footprint holds no pixel centre of the rect (and for a NaN footprint). Pixel x
  /// has its centre at x + 0.5.
  static bool pixel_range(const Box2& bx, double pad, const Pixels& px, int& xa, int& xb, int& ya, int& yb) {
    return centre_range({bx.x0 - pad - 0.5, bx.x1 + pad - 0.5, bx.y0 - pad - 0.5, bx.y1 + pad - 0.5}, px, xa, xb, ya,
                        yb);
  }
  /// The same for a box already padded and moved by half a pixel: the pixels x with
  /// c.x0 <= x <= c.x1 (and likewise y) inside the rect.
  [[gnu::always_inline]] static bool centre_range(const Box2& c, const Pixels& px, int& xa, int& xb, int& ya, int& yb) {
    const double lx = std::max(std::ceil(c.x0), px.x0), hx = std::min(std::floor(c.x1), px.x1);
    const double ly = std::max(std::ceil(c.y0), px.y0), hy = std::min(std::floor(c.y1), px.y1);
    if (!(lx <= hx && ly <= hy)) return false;
    xa = static_cast<int>(lx);
    xb = static_cast<int>(hx);
    ya = static_cast<int>(ly);
    yb = static_cast<int>(hy);
    return true;
  }

  // --- the passes (each in its own file) --------------------------------------------
  /// shaft.cpp: the vertices whose faces can meet `rect`'s rays, in sweep order (non-
  /// decreasing depth, ties by linear index), each with the mask of faces it projects.
  void build_shaft(const PixelRect& rect, std::vector<Vert>& verts, SweepCounters& k) const;
  /// sweep.cpp: project the faces of `verts` (in sweep order) onto `rect` and composite
  /// every pixel of it. `verts` may hold more than the rect's shaft (bands.cpp passes a
  /// superset): extra vertices' faces cross none of its rays.
  /// It asks for output lines ahead of its writes down to row `ahead_y1` (rect.y1, or the
  /// end of a band's block: the next band's rows).
  void project(const PixelRect& rect, std::span<const Vert> verts, Image& img, std::vector<double>* exact,
               SweepCounters& k, int ahead_y1) const;
  /// Asks the cache for the lines of `rect`'s output pixels ahead of their writes (a hint:
  /// no bits change). The callers ask for a rect's first kPrefetchRows rows before its shaft
  /// work, and project() for each later row while it writes the one kPrefetchRows above.
  /// Without it a tile's cost depended on the tile before it (the first tile of each row of
  /// tiles cost twice its empty neighbours): docs/kernel.md, "Output lines asked for ahead".
  /// Inlined before GCC's pure-const pass: left a function of its own, GCC 12 at -O2 found
  /// it had no side effect (a prefetch is not one) and deleted every call.
  [[gnu::always_inline]] static void prefetch_pixels(const PixelRect& rect, const Image& img) {
    if (rect.empty()) return;
    constexpr std::ptrdiff_t kLine = 64;
    for (int y = rect.y0; y < rect.y1; ++y) {
      const auto* a = reinterpret_cast<const char*>(img.pixel(rect.x0, y));
      const auto* last = reinterpret_cast<const char*>(img.pixel(rect.x1 - 1, y) + 4) - 1;  // the row's last byte
      for (const char* c = a; c < last; c += kLine) __builtin_prefetch(c, 1, 3);
      __builtin_prefetch(last, 1, 3);  // the line the stride may have stepped over
    }
  }
  /// shaft + project on one rect.
  SweepCounters sweep(const PixelRect& rect, Image& img, std::vector<double>* exact) const;
  /// bands.cpp: the pixel rows a vertex's projected faces can reach (for project's filter).
  RowSpan row_span(std::int64_t key) const;
  /// Orthographic: project()'s screen row of the vertex of `key`, its sum in the same order
  /// with the products read from row_terms: the same bits, without three conversions and
  /// three multiplications (render_bands computes it for every vertex of a task's shaft).
  double ortho_row(std::int64_t key) const {
    std::int64_t vi[3];
    unpack_vertex(static_cast<std::uint64_t>(key) >> 3, vi);
    const double y =
        ((aff0[1] + row_terms[0][static_cast<std::size_t>(vi[0])]) + row_terms[1][static_cast<std::size_t>(vi[1])]) +
        row_terms[2][static_cast<std::size_t>(vi[2])];
#ifndef NDEBUG  // the sanitizer builds check the bits against project()'s
    const double py = project(vi[0], vi[1], vi[2])[1];
    assert(y == py || (y != y && py != py));
#endif
    return y;
  }
  /// rays.cpp: each pixel's fragments generated along its ray (render.traversal "rays").
  SweepCounters rays(const PixelRect& rect, Image& img, std::vector<double>* exact) const;
  void trace(const Ray& r, const std::pair<double, double>& depths, PixelState& st, SweepCounters& k) const;
  template <int A>
  bool next_crossing(const Ray& r, PlaneWalk& w, Frag& out, SweepCounters& k) const;
  bool next_crossing(int a, const Ray& r, PlaneWalk& w, Frag& out, SweepCounters& k) const;
  /// Rays with skipping on: the classification's empty_distance() and its blocks per axis
  /// (null otherwise).
  const std::uint8_t* empty_dist = nullptr;
  std::int64_t db[3] = {0, 0, 0};
  /// Per screen bin, the depth range a ray must walk (rays only; empty range: nothing there).
  std::vector<std::pair<double, double>> bin_depth;
  /// frame.cpp: the points (vertices of live cells) that project into `rect`, from a
  /// per-pixel summed-area table built on first use.
  double points_in(const PixelRect& rect) const;
  /// The summed-area table points_in() reads (vertices of live cells per pixel), built once.
  void build_points_table() const;
  /// build_points_table()'s pass, counting in slots of type Count.
  template <class Count>
  void count_points() const;
  mutable std::once_flag points_once;
  mutable std::vector<double> points_sat;
  /// oracle.cpp: per-pixel 3D-DDA over dilated cells, every candidate face tested.
  SweepCounters oracle(const PixelRect& rect, Image& img) const;
};

}  // namespace parz::sweep
