// The RZSweep kernel. See kernel.hpp for the contract; design §3 for the mathematics.
//
// One per-pixel function decides everything a pixel gets: the ray (Camera::ray), the face
// crossing (hit), the segment integral (integrate_segment) and the compositing step
// (composite). The sweep and the oracle both call exactly these, so they agree bit for bit,
// and a pixel gets the same bits whichever rect (tile, band) renders it.
#include "parz/sweep/kernel.hpp"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <type_traits>

#include "parz/sweep/error.hpp"
#include "parz/sweep/integrate.hpp"

namespace parz::sweep {

SweepCounters& SweepCounters::operator+=(const SweepCounters& o) {
  points += o.points; faces += o.faces; fragments += o.fragments; segments += o.segments;
  early_terminated += o.early_terminated;
  peak_pending = std::max(peak_pending, o.peak_pending);
  pending_capacity = std::max(pending_capacity, o.pending_capacity);
  return *this;
}

// ---------------------------------------------------------------- classification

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

// ---------------------------------------------------------------- frame internals

namespace {

constexpr std::int64_t kBrick = Classification::kBrick;
constexpr int kBin = 32;             // screen bin side in pixels
constexpr int kBlock = Frame::kBlockPixels;
constexpr double kFacePad = 1e-3;    // pixels: conservative face footprints
constexpr double kShaftPad = 2e-3;   // pixels: cells' footprints must contain their faces'
constexpr int kCoordBits = 20;       // per axis in a packed vertex key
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
  double z;  // view depth (clamped into [owner depth, face max depth])
  double s;  // scalar
  std::uint64_t key;  // axis << 62 | face id: the tie-breaks of the strict total order
};
inline bool before(const Frag& a, const Frag& b) { return a.z < b.z || (a.z == b.z && a.key < b.key); }

struct FaceGeom {
  int a, b, c;                 // normal axis and the two in-plane axes
  std::int64_t ia, jb, jc;     // plane index along a; cell indices along b and c
  double v00, v10, v01, v11;   // samples at (jb,jc), (jb+1,jc), (jb,jc+1), (jb+1,jc+1)
  double dlo, dhi;             // clamp range of fragment depths
  bool close_b, close_c;       // the non-owner edge is the volume's boundary: closed there too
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

}  // namespace

struct Frame::Impl {
  const Volume& vol;
  const TransferFunction& tf;
  const Classification& cls;
  const Camera& cam;
  RenderSettings set;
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
  double inv_sp[3];
  double depth_span[3];                     // upper bound of a face's depth extent beyond its owner
  double aff0[2] = {0, 0}, aff[3][2] = {};  // orthographic: screen position is affine in (i, j, k)

  Impl(const Classification& c, const Camera& camera, const RenderSettings& s)
      : vol(c.volume()), tf(c.transfer_function()), cls(c), cam(camera), set(s) {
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
        star_offsets = {std::min(star_offsets.x0, p[0] - p0[0] + cell_offsets.x0), std::max(star_offsets.x1, p[0] - p0[0] + cell_offsets.x1),
                        std::min(star_offsets.y0, p[1] - p0[1] + cell_offsets.y0), std::max(star_offsets.y1, p[1] - p0[1] + cell_offsets.y1)};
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
    bins_x = (cam.width() + kBin - 1) / kBin;
    bins_y = (cam.height() + kBin - 1) / kBin;
    bins.resize(static_cast<std::size_t>(bins_x) * static_cast<std::size_t>(bins_y));
    for (std::size_t id = 0; id < nbricks; ++id) {
      if (!brick_live[id]) continue;
      const Box2& bx = brick_box[id];
      if (bx.x1 < 0 || bx.y1 < 0 || bx.x0 > cam.width() || bx.y0 > cam.height()) continue;
      const int x0 = std::clamp(static_cast<int>(std::floor(bx.x0 / kBin)), 0, bins_x - 1);
      const int x1 = std::clamp(static_cast<int>(std::floor(bx.x1 / kBin)), 0, bins_x - 1);
      const int y0 = std::clamp(static_cast<int>(std::floor(bx.y0 / kBin)), 0, bins_y - 1);
      const int y1 = std::clamp(static_cast<int>(std::floor(bx.y1 / kBin)), 0, bins_y - 1);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) bins[static_cast<std::size_t>(y) * bins_x + x].push_back(static_cast<std::uint32_t>(id));
    }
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
  double value(const std::int64_t* v) const { return vol.samples[static_cast<std::size_t>(v[0] + n[0] * (v[1] + n[1] * v[2]))]; }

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
    constexpr int B = (A + 1) % 3, C = (A + 2) % 3;
    const double da = r.d[A];
    if (da == 0) return false;  // ray parallel to the face
    const double t = (static_cast<double>(f.ia) * sp[A] - r.o[A]) / da;
    const double ub = (r.o[B] + t * r.d[B]) * inv_sp[B] - static_cast<double>(f.jb);
    const double uc = (r.o[C] + t * r.d[C]) * inv_sp[C] - static_cast<double>(f.jc);
    // closed on the owner's side, open on the other, except at the volume's boundary
    if (fwd[B] > 0 ? !(ub >= 0 && (ub < 1 || (f.close_b && ub == 1))) : !(ub <= 1 && (ub > 0 || (f.close_b && ub == 0))))
      return false;
    if (fwd[C] > 0 ? !(uc >= 0 && (uc < 1 || (f.close_c && uc == 1))) : !(uc <= 1 && (uc > 0 || (f.close_c && uc == 0))))
      return false;
    out.s = (1 - ub) * (1 - uc) * f.v00 + ub * (1 - uc) * f.v10 + (1 - ub) * uc * f.v01 + ub * uc * f.v11;
    out.z = std::clamp(t, f.dlo, f.dhi);
    out.key = f.key;
    return true;
  }
  bool hit(const Ray& r, const FaceGeom& f, Frag& out) const {
    return f.a == 0 ? hit<0>(r, f, out) : (f.a == 1 ? hit<1>(r, f, out) : hit<2>(r, f, out));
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
          const SegmentColor sc = integrate_segment(tf, px.front.s, f.s, dz * r.d_length);
          for (int c = 0; c < 3; ++c) px.C[c] += px.T * sc.rgb[c];
          px.T *= sc.zeta;
          ++k.segments;
          if (px.T < set.early_termination) {
            px.done = true;
            ++k.early_terminated;
          }
        }
      }
    }
    px.front = f;
    px.has_front = true;
  }

  static void write_pixel(const PixelState& px, Image& img, int x, int y, std::vector<double>* exact = nullptr) {
    if (exact) {
      double* e = exact->data() + (static_cast<std::size_t>(y) * img.width + x) * 4;
      e[0] = px.C[0];
      e[1] = px.C[1];
      e[2] = px.C[2];
      e[3] = 1 - px.T;
    }
    float* o = img.pixel(x, y);
    o[0] = static_cast<float>(px.C[0]);
    o[1] = static_cast<float>(px.C[1]);
    o[2] = static_cast<float>(px.C[2]);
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
    return centre_range({bx.x0 - pad - 0.5, bx.x1 + pad - 0.5, bx.y0 - pad - 0.5, bx.y1 + pad - 0.5}, px, xa, xb, ya, yb);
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

  SweepCounters sweep(const PixelRect& rect, Image& img, std::vector<double>* exact) const;
  SweepCounters oracle(const PixelRect& rect, Image& img) const;
};

// ---------------------------------------------------------------- the sweep

namespace {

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
  std::vector<std::uint8_t> mark;
  std::vector<std::uint32_t> cand, bricks;
  std::size_t K = 4;  // fragment slots per pixel; grows when a pixel needs more, and stays
};
Workspace& workspace() {
  thread_local Workspace ws;
  return ws;
}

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

SweepCounters Frame::Impl::sweep(const PixelRect& rect, Image& img, std::vector<double>* exact) const {
  SweepCounters k;
  Workspace& ws = workspace();
  const int w = rect.width(), h = rect.height();
  const Pixels rpx(rect);
  const std::size_t npix = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  if (ws.px.size() < npix) {
    ws.px.resize(npix);
    ws.rays.resize(npix);
  }
  ws.touched.assign(npix, 0);

  if (cls.has_cells()) {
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
    auto& verts = ws.verts;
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

    // 3. sweep: each vertex projects the 3 faces it owns; fragments are kept per pixel in the
    //    strict order and composited as soon as they are final (target-z)
    std::size_t K = ws.K;
    if (ws.pend.size() < npix * K) ws.pend.resize(npix * K);
    std::uint64_t pending_now = 0;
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
    // one face with normal axis A, owned by vertex vi at depth d_owner, over the pixel
    // centres x in [xa, xb], y in [ya, yb] of its box
    auto project_face = [&]<int A>(std::integral_constant<int, A>, const std::int64_t* vi, double d_owner,
                                   int xa, int xb, int ya, int yb) {
      constexpr int B = (A + 1) % 3, C = (A + 2) % 3;
      const std::int64_t jb = fwd[B] > 0 ? vi[B] : vi[B] - 1;
      const std::int64_t jc = fwd[C] > 0 ? vi[C] : vi[C] - 1;
      FaceGeom f;
      bool have_f = false;  // its samples are read at its first pixel that is not done
      for (int y = ya; y <= yb; ++y)
        for (int x = xa; x <= xb; ++x) {
          const std::size_t p = static_cast<std::size_t>(y - rect.y0) * w + (x - rect.x0);
          // touched: 0 untouched, 1 live, 2 done (early-terminated): done pixels cost one byte
          if (ws.touched[p] == 2) continue;
          if (!have_f) {
            f = face_geom<A>(vi[A], jb, jc, d_owner);
            have_f = true;
            ++k.faces;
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
          if (st.count == K) {
            // Full: composite what is final. Everything in front of this face's owner is: no
            // later face can precede it. Compositing waits until a pixel's slots are full, so
            // that it runs a few fragments at a time; the order it goes in is the same.
            Frag* q = ws.pend.data() + p * K;
            std::uint32_t used = 0;
            while (used < st.count && q[used].z < d_owner && !st.done) composite(st, q[used++], ws.rays[p], k);
            if (st.done) {
              pending_now -= st.count;
              st.count = 0;
              ws.touched[p] = 2;
              continue;
            }
            if (used) {
              std::copy(q + used, q + st.count, q);
              st.count -= used;
              pending_now -= used;
            }
            if (st.count == K) grow();
          }
          Frag* q = ws.pend.data() + p * K;
          std::uint32_t m = st.count++;
          while (m > 0 && before(fr, q[m - 1])) {  // insertion from the back: arrivals are nearly sorted
            q[m] = q[m - 1];
            --m;
          }
          q[m] = fr;
          ++pending_now;
          k.peak_pending = std::max(k.peak_pending, pending_now);
        }
    };
    // Which faces it projects was decided in the shaft walk. The pixel ranges are found here,
    // so that the faces whose box holds no pixel centre (about a third, when cells project
    // to about a pixel) cost no call. Orthographic: a fixed offset from the owner's position,
    // with the padding and the half-pixel folded in (rounding of about 1e-13 px, far inside
    // kFacePad).
    const bool ortho = !cam.perspective();
    Box2 centre_offsets[3];
    for (int a = 0; a < 3; ++a)
      centre_offsets[a] = {owner_offsets[a].x0 - kFacePad - 0.5, owner_offsets[a].x1 + kFacePad - 0.5,
                           owner_offsets[a].y0 - kFacePad - 0.5, owner_offsets[a].y1 + kFacePad - 0.5};
    for (const auto& vertex : verts) {
      const double d_owner = vertex.first;  // named copies: clang 14 cannot capture structured bindings
      const std::int64_t key = vertex.second;
      std::int64_t vi[3];
      unpack_vertex(key >> 3, vi);
      const std::array<double, 2> pv = ortho ? project(vi[0], vi[1], vi[2]) : std::array<double, 2>{0, 0};
      auto each = [&]<int A>(std::integral_constant<int, A> axis) {
        int xa, xb, ya, yb;
        if (ortho) {
          const Box2& o = centre_offsets[A];
          if (!centre_range({pv[0] + o.x0, pv[0] + o.x1, pv[1] + o.y0, pv[1] + o.y1}, rpx, xa, xb, ya, yb)) return;
        } else if (!pixel_range(face_box<A>(vi), kFacePad, rpx, xa, xb, ya, yb)) {
          return;
        }
        project_face(axis, vi, d_owner, xa, xb, ya, yb);
      };
      if (key & 1) each(std::integral_constant<int, 0>{});
      if (key & 2) each(std::integral_constant<int, 1>{});
      if (key & 4) each(std::integral_constant<int, 2>{});
    }
    for (std::size_t p = 0; p < npix; ++p) {
      if (!ws.touched[p]) continue;
      const Frag* q = ws.pend.data() + p * K;
      for (std::uint32_t m = 0; m < ws.px[p].count && !ws.px[p].done; ++m) composite(ws.px[p], q[m], ws.rays[p], k);
    }
    k.pending_capacity = npix * K;
  }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * w + x;
      if (ws.touched[p]) write_pixel(ws.px[p], img, rect.x0 + x, rect.y0 + y, exact);
      else write_pixel(PixelState{}, img, rect.x0 + x, rect.y0 + y, exact);
    }
  return k;
}

// ---------------------------------------------------------------- the oracle

SweepCounters Frame::Impl::oracle(const PixelRect& rect, Image& img) const {
  SweepCounters k;
  struct FaceRef {
    int a;
    std::int64_t ia, jb, jc;
    bool operator<(const FaceRef& o) const {
      return std::tie(a, ia, jb, jc) < std::tie(o.a, o.ia, o.jb, o.jc);
    }
    bool operator==(const FaceRef& o) const { return a == o.a && ia == o.ia && jb == o.jb && jc == o.jc; }
  };
  std::vector<FaceRef> faces;
  std::vector<Frag> frags;
  for (int y = rect.y0; y < rect.y1; ++y)
    for (int x = rect.x0; x < rect.x1; ++x) {
      PixelState st;
      const Ray r = cam.ray(x, y);
      if (cls.has_cells()) {
        // entry and exit of the bounding box (slabs)
        double t0 = -std::numeric_limits<double>::infinity(), t1 = std::numeric_limits<double>::infinity();
        bool miss = false;
        for (int a = 0; a < 3; ++a) {
          const double lo = 0, hi = static_cast<double>(nc[a]) * sp[a];
          if (r.d[a] == 0) {
            if (r.o[a] < lo || r.o[a] > hi) miss = true;
            continue;
          }
          double ta = (lo - r.o[a]) / r.d[a], tb = (hi - r.o[a]) / r.d[a];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
        }
        if (!miss && t0 <= t1) {
          // 3D-DDA through the cells, every visited cell dilated by one: candidate faces
          faces.clear();
          const double span = t1 - t0;
          const double tin = t0 - 1e-9 * (1 + std::abs(t0)) - 1e-12 * span;
          std::int64_t cell[3];
          double tmax[3], tdelta[3];
          int step[3];
          for (int a = 0; a < 3; ++a) {
            const double p = (r.o[a] + std::max(t0, tin) * r.d[a]) / sp[a];
            cell[a] = std::clamp(static_cast<std::int64_t>(std::floor(p)), std::int64_t{0}, nc[a] - 1);
            if (r.d[a] > 0) {
              step[a] = 1;
              tmax[a] = (static_cast<double>(cell[a] + 1) * sp[a] - r.o[a]) / r.d[a];
              tdelta[a] = sp[a] / r.d[a];
            } else if (r.d[a] < 0) {
              step[a] = -1;
              tmax[a] = (static_cast<double>(cell[a]) * sp[a] - r.o[a]) / r.d[a];
              tdelta[a] = -sp[a] / r.d[a];
            } else {
              step[a] = 0;
              tmax[a] = std::numeric_limits<double>::infinity();
              tdelta[a] = 0;
            }
          }
          while (true) {
            for (std::int64_t dz = -1; dz <= 1; ++dz)
              for (std::int64_t dy = -1; dy <= 1; ++dy)
                for (std::int64_t dx = -1; dx <= 1; ++dx) {
                  const std::int64_t c[3] = {cell[0] + dx, cell[1] + dy, cell[2] + dz};
                  if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] >= nc[0] || c[1] >= nc[1] || c[2] >= nc[2]) continue;
                  // a projected face has a live adjacent cell, and the ray passes through or
                  // beside both of a crossed face's cells: live cells' faces suffice
                  if (!cell_live(c[0], c[1], c[2])) continue;
                  for (int a = 0; a < 3; ++a) {
                    const int b = (a + 1) % 3, cc = (a + 2) % 3;
                    faces.push_back({a, c[a], c[b], c[cc]});
                    faces.push_back({a, c[a] + 1, c[b], c[cc]});
                  }
                }
            const int a = tmax[0] <= tmax[1] && tmax[0] <= tmax[2] ? 0 : (tmax[1] <= tmax[2] ? 1 : 2);
            if (tmax[a] > t1 || step[a] == 0) break;
            cell[a] += step[a];
            if (cell[a] < 0 || cell[a] >= nc[a]) break;
            tmax[a] += tdelta[a];
          }
          std::sort(faces.begin(), faces.end());
          faces.erase(std::unique(faces.begin(), faces.end()), faces.end());
          frags.clear();
          for (const auto& fr : faces) {
            if (!face_projected(fr.a, fr.ia, fr.jb, fr.jc)) continue;
            Frag out;
            if (hit(r, face_geom(fr.a, fr.ia, fr.jb, fr.jc), out)) frags.push_back(out);
          }
          std::sort(frags.begin(), frags.end(), before);
          k.fragments += frags.size();
          for (const auto& f : frags) {
            if (st.done) break;
            composite(st, f, r, k);
          }
        }
      }
      write_pixel(st, img, x, y);
    }
  return k;
}

// ---------------------------------------------------------------- Frame

Frame::Frame(const Classification& cls, const Camera& camera, const RenderSettings& settings)
    : cls_(&cls), cam_(&camera), settings_(settings) {
  const auto t0 = std::chrono::steady_clock::now();
  impl_ = new Impl(cls, camera, settings);
  setup_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
Frame::~Frame() { delete impl_; }

namespace {
void check_rect(const PixelRect& r, const Image& img, const Camera& cam) {
  if (img.width != cam.width() || img.height != cam.height())
    throw std::invalid_argument("image is " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                                ", the camera renders " + std::to_string(cam.width()) + "x" + std::to_string(cam.height()));
  if (r.x0 < 0 || r.y0 < 0 || r.x1 > img.width || r.y1 > img.height || r.x0 > r.x1 || r.y0 > r.y1)
    throw std::invalid_argument("rect outside the image");
}
}  // namespace

SweepCounters Frame::render(const PixelRect& rect, Image& image, std::vector<double>* exact) const {
  check_rect(rect, image, *cam_);
  if (exact && exact->size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 4)
    throw std::invalid_argument("exact buffer must hold width*height*4 doubles");
  if (rect.empty()) return {};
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

std::vector<double> Frame::estimate_points(std::span<const PixelRect> rects) const {
  const Impl& m = *impl_;
  const int w = cam_->width(), h = cam_->height();
  // one pass over the vertices of live cells: a count per pixel, then a summed-area table
  std::vector<double> sat(static_cast<std::size_t>(w + 1) * static_cast<std::size_t>(h + 1), 0.0);
  if (cls_->has_cells()) {
    for (std::int64_t k = 0; k < m.n[2]; ++k)
      for (std::int64_t j = 0; j < m.n[1]; ++j)
        for (std::int64_t i = 0; i < m.n[0]; ++i) {
          // a vertex's 8 incident cells are the block whose min corner is (i-1, j-1, k-1);
          // without skipping every vertex of a volume with cells is swept
          if (m.set.skip_empty && !cls_->block_active(i - 1, j - 1, k - 1)) continue;
          const auto p = m.project(i, j, k);
          const double fx = std::floor(p[0]), fy = std::floor(p[1]);
          if (fx < 0 || fy < 0 || fx >= w || fy >= h) continue;
          sat[static_cast<std::size_t>(fy + 1) * (w + 1) + static_cast<std::size_t>(fx + 1)] += 1;
        }
    for (int y = 1; y <= h; ++y)
      for (int x = 1; x <= w; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * (w + 1) + x;
        sat[i] += sat[i - 1] + sat[i - (w + 1)] - sat[i - (w + 1) - 1];
      }
  }
  std::vector<double> out;
  out.reserve(rects.size());
  for (const auto& r : rects) {
    auto at = [&](int x, int y) { return sat[static_cast<std::size_t>(y) * (w + 1) + x]; };
    out.push_back(r.empty() ? 0.0 : at(r.x1, r.y1) - at(r.x0, r.y1) - at(r.x1, r.y0) + at(r.x0, r.y0));
  }
  return out;
}

// ---------------------------------------------------------------- converged reference

void render_reference(const Classification& cls, const Camera& cam, const PixelRect& rect, Image& img, double step) {
  check_rect(rect, img, cam);
  const Volume& v = cls.volume();
  const TransferFunction& tf = cls.transfer_function();
  const auto nc = cls.cells();
  const double smin = std::min({v.spacing[0], v.spacing[1], v.spacing[2]});
  for (int y = rect.y0; y < rect.y1; ++y)
    for (int x = rect.x0; x < rect.x1; ++x) {
      double C[3] = {0, 0, 0}, T = 1;
      const Ray r = cam.ray(x, y);
      double t0 = -std::numeric_limits<double>::infinity(), t1 = std::numeric_limits<double>::infinity();
      bool miss = !cls.has_cells();
      for (int a = 0; a < 3 && !miss; ++a) {
        const double hi = static_cast<double>(nc[a]) * v.spacing[a];
        if (r.d[a] == 0) {
          miss = r.o[a] < 0 || r.o[a] > hi;
          continue;
        }
        double ta = -r.o[a] / r.d[a], tb = (hi - r.o[a]) / r.d[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
      }
      if (!miss && t0 < t1) {
        const double hdepth = step * smin / r.d_length;
        const auto ns = static_cast<std::int64_t>(std::ceil((t1 - t0) / hdepth));
        const double dt = (t1 - t0) / static_cast<double>(ns);
        const double dl = dt * r.d_length;
        for (std::int64_t s = 0; s < ns; ++s) {
          const double t = t0 + (static_cast<double>(s) + 0.5) * dt;
          std::int64_t c[3];
          double f[3];
          for (int a = 0; a < 3; ++a) {
            const double u = (r.o[a] + t * r.d[a]) / v.spacing[a];
            c[a] = std::clamp(static_cast<std::int64_t>(std::floor(u)), std::int64_t{0}, nc[a] - 1);
            f[a] = std::clamp(u - static_cast<double>(c[a]), 0.0, 1.0);
          }
          if (!cls.active(c[0], c[1], c[2])) continue;  // no opacity anywhere in the cell
          double val = 0;
          for (int q = 0; q < 8; ++q) {
            const double wq = ((q & 1) ? f[0] : 1 - f[0]) * ((q & 2) ? f[1] : 1 - f[1]) * ((q & 4) ? f[2] : 1 - f[2]);
            val += wq * v.at(c[0] + (q & 1), c[1] + ((q >> 1) & 1), c[2] + ((q >> 2) & 1));
          }
          const double a = tf.tau(val) * dl;
          if (a <= 0) continue;
          const double e = std::exp(-a);
          const auto rgb = tf.rgb(val);
          for (int ch = 0; ch < 3; ++ch) C[ch] += T * rgb[ch] * -std::expm1(-a);
          T *= e;
        }
      }
      float* o = img.pixel(x, y);
      o[0] = static_cast<float>(C[0]);
      o[1] = static_cast<float>(C[1]);
      o[2] = static_cast<float>(C[2]);
      o[3] = static_cast<float>(1 - T);
    }
}

}  // namespace parz::sweep
