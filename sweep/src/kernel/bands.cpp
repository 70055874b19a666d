// The bands of one task sharing its shaft. A banded policy (job sharing,
// timestamp re-splitting) hands a task's rows out a band at a time; rendering each band as a
// rect of its own would walk and sort the shaft of every band again, and a band of 4 rows
// has nearly as many shaft vertices as a whole 64-row block. Here the task's blocks (the
// same 64-pixel blocks render() sweeps it in) find and sort their shaft once, when the first
// band reaches them, and keep it with the first and last pixel row each vertex's faces can
// reach (a byte each). A band's list is then the vertices whose rows meet the band's, read
// out of the sorted shaft in its order: 64 vertices' row bytes are compared at a time into a
// mask, and only the vertices the mask holds are read. Every band sweeps a sublist of the
// whole shaft, in its order, and that sublist holds every face that can reach the band's
// rows. A pixel gets the fragments of the faces that cross its ray, in the strict order,
// whichever shaft holds them (design §3.7): the bits are those of render() on each band.
#include <bit>
#include <cstring>

#include "frame_impl.hpp"

namespace parz::sweep {
namespace {

static_assert(Frame::kBlockPixels < 128,
              "a block's rows are bytes below 128 (BlockShaft keeps them; list_band tests eight at once)");

constexpr std::uint8_t kNoRow = 127;  // a first row after every band's (list_band's bytes stay below 128)

/// One block's shaft, with the rows each vertex reaches.
struct BlockShaft {
  // The block's shaft in sweep order, less what reaches none of its rows: each vertex's key
  // (its depth is computed again when listed, by the same code: the same bits) and the first
  // and last row its faces reach, from gy0 and clamped to the block. 10 bytes a vertex: a
  // band's vertices are spread over the whole shaft, which for mri_head (72 k vertices a
  // block) then stays in the second-level cache.
  std::vector<std::int64_t> keys;
  std::vector<std::uint8_t> first_row, last_row;
  std::size_t size = 0;
  std::vector<Vert> band;  // the current band's list (its first `band_size` entries)
  std::size_t band_size = 0;
  int asked_y1 = 0;  // the rows above it have had their output lines asked for (prefetch_pixels)
};

/// The shafts of one row of a task's blocks, kept while bands go down that row.
struct BandWorkspace {
  std::vector<BlockShaft> blocks;
  std::vector<std::uint8_t> built;
  std::vector<Vert> sorted;
};
BandWorkspace& band_workspace() {
  thread_local BandWorkspace ws;
  return ws;
}

}  // namespace

RowSpan Frame::Impl::row_span(std::int64_t key) const {
  // the same bounds sweep.cpp tests each face against, so no face that would reach a pixel
  // of a band is left out of its list
  if (!cam.perspective()) {
    // the union of the faces' offsets for the vertex's face mask, added once (rounding is
    // monotone, so the sum with the smallest offset is the smallest of the sums)
    const double y = ortho_row(key);
    const double lo = y + mask_centres[key & 7].y0, hi = y + mask_centres[key & 7].y1;
    if (!(lo <= hi)) return {1, 0};
    return {to_row(lo, false), to_row(hi, true)};
  }
  std::int64_t vi[3];
  unpack_vertex(static_cast<std::uint64_t>(key) >> 3, vi);
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  auto face = [&]<int A>(std::integral_constant<int, A>) {
    const Box2 bx = face_box<A>(vi);
    lo = std::min(lo, bx.y0 - kFacePad - 0.5);
    hi = std::max(hi, bx.y1 + kFacePad - 0.5);
  };
  if (key & 1) face(std::integral_constant<int, 0>{});
  if (key & 2) face(std::integral_constant<int, 1>{});
  if (key & 4) face(std::integral_constant<int, 2>{});
  if (!(lo <= hi)) return {1, 0};  // no face, or a NaN footprint: reaches no row
  return {to_row(lo, false), to_row(hi, true)};
}

namespace {

/// Keep the sorted shaft of block rows [gy0, gy1) with the rows each vertex reaches, from gy0;
/// the vertices that reach none of those rows are dropped.
void keep_rows(const Frame::Impl& f, BlockShaft& b, const std::vector<Vert>& sorted, int gy0, int gy1) {
  const std::size_t n = sorted.size(), padded = (n + 63) / 64 * 64;  // list_band reads whole words of 64
  if (b.keys.size() < padded) {
    b.keys.resize(padded);
    b.first_row.resize(padded);
    b.last_row.resize(padded);
  }
  const bool ortho = !f.cam.perspective();
  std::size_t o = 0;
  const double block0 = gy0, block1 = gy1 - 1;
  for (const Vert& v : sorted) {
    // the rows, clamped to the block's: an empty span, or one outside the block, leaves
    // first > last
    double first, last;
    if (ortho) {
      // row_span()'s rows, with the clamp to the block in place of to_row()'s (the same rows
      // inside it; a NaN span fails the test below too)
      const double y = f.ortho_row(v.second);
      const auto& m = f.mask_centres[v.second & 7];
      first = std::max(std::ceil(y + m.y0), block0);
      last = std::min(std::floor(y + m.y1), block1);
    } else {
      const RowSpan r = f.row_span(v.second);
      first = std::max<double>(r.y0, block0);
      last = std::min<double>(r.y1, block1);
    }
#ifndef NDEBUG  // the sanitizer builds check the shortcut against the rows row_span() gives
    {
      const RowSpan r = f.row_span(v.second);
      const bool kept = r.y0 <= r.y1 && r.y1 >= gy0 && r.y0 < gy1;
      assert(kept == (first <= last));
      assert(!kept || (first == std::max(r.y0, gy0) && last == std::min(r.y1, gy1 - 1)));
    }
#endif
    if (!(first <= last)) continue;
    b.keys[o] = v.second;
    b.first_row[o] = static_cast<std::uint8_t>(static_cast<int>(first) - gy0);
    b.last_row[o++] = static_cast<std::uint8_t>(static_cast<int>(last) - gy0);
  }
  b.size = o;
  // the last word's tail: in no band
  std::fill(b.first_row.begin() + static_cast<std::ptrdiff_t>(o),
            b.first_row.begin() + static_cast<std::ptrdiff_t>((o + 63) / 64 * 64), kNoRow);
  if (b.band.size() < o) b.band.resize(o);
  b.band_size = 0;
  b.asked_y1 = gy0;
}

/// Make b's list that of the band of rows [y0, y1) (block rows from gy0): the vertices that
/// reach one of its rows, in sweep order. Which they are is found 64 at a time, as a mask
/// from the two row bytes (eight at once; no branch per vertex), and only those are read and
/// listed. Against a list kept from band to band and merged with each new strip's
/// vertices, this made 4-row bands 1.01-1.03x and 16-row bands 1.06-1.07x faster
/// (docs/policies.md).
void list_band(const Frame::Impl& f, BlockShaft& b, int y0, int y1, int gy0) {
  const std::int64_t* const keys = b.keys.data();
  const std::uint8_t* const first = b.first_row.data();
  const std::uint8_t* const last = b.last_row.data();
  const int r0 = y0 - gy0, r1 = y1 - gy0;
  Vert* const out = b.band.data();
  std::size_t o = 0;
  // Eight row bytes at a time in a 64-bit word, the same code on every machine. Rows are
  // below kBlockPixels and kNoRow is 127, so in each byte (0x80 + r1 - 1) - first and
  // (0x80 + last) - r0 neither borrow from the next byte nor go below 0, and their high bits
  // are first < r1 and last >= r0. The multiplication gathers the 8 high bits into the top
  // byte, byte i at bit 56 + i: every product of a bit and the constant lands on a bit of its
  // own, so none carries.
  constexpr std::uint64_t kOnes = 0x0101010101010101, kHigh = 0x8080808080808080, kGather = 0x0102040810204080;
  const std::uint64_t before = kOnes * static_cast<std::uint64_t>(0x80 + r1 - 1),
                      after = kOnes * static_cast<std::uint64_t>(r0);
  for (std::size_t base = 0; base < b.size; base += 64) {
    std::uint64_t w = 0;
    for (int q = 0; q < 8; ++q) {
      std::uint64_t fr, lr;
      std::memcpy(&fr, first + base + 8 * q, 8);
      std::memcpy(&lr, last + base + 8 * q, 8);
      if constexpr (std::endian::native == std::endian::big) {  // byte i at bits 8i .. 8i + 7
        fr = __builtin_bswap64(fr);
        lr = __builtin_bswap64(lr);
      }
      const std::uint64_t in = (before - fr) & ((lr | kHigh) - after) & kHigh;
      w |= ((in >> 7) * kGather >> 56) << (8 * q);
    }
#ifndef NDEBUG  // the sanitizer builds check the mask against the test it stands for
    for (int t = 0; t < 64; ++t) assert(((w >> t) & 1) == (first[base + t] < r1 && last[base + t] >= r0 ? 1u : 0u));
#endif
    while (w) {
      const std::size_t r = base + static_cast<std::size_t>(std::countr_zero(w));
      std::int64_t g[3];
      unpack_vertex(static_cast<std::uint64_t>(keys[r]) >> 3, g);
      out[o++] = {f.vdepth(g[0], g[1], g[2]), keys[r]};
      w &= w - 1;
    }
  }
  b.band_size = o;
}

}  // namespace

SweepCounters Frame::render_bands(const PixelRect& task, Image& image, const BandFeed& next) const {
  check_rect(task, image, *cam_);
  SweepCounters k;
  const int w = task.width(), h = task.height();
  const int nx = std::max(1, (w + kBlockPixels - 1) / kBlockPixels),
            ny = std::max(1, (h + kBlockPixels - 1) / kBlockPixels);
  auto col = [&](int i) { return task.x0 + static_cast<int>(static_cast<std::int64_t>(w) * i / nx); };
  auto row = [&](int j) { return task.y0 + static_cast<int>(static_cast<std::int64_t>(h) * j / ny); };
  BandWorkspace& bw = band_workspace();
  if (bw.blocks.size() < static_cast<std::size_t>(nx)) bw.blocks.resize(static_cast<std::size_t>(nx));
  bw.built.assign(static_cast<std::size_t>(nx), 0);
  int group = 0, below = task.y0;  // the block row whose shafts bw holds; where the last band ended
  while (const auto band = next()) {
    const PixelRect& b = *band;
    PARZ_CHECK(b.x0 == task.x0 && b.x1 == task.x1 && b.y0 >= below && b.y1 <= task.y1 && b.y0 <= b.y1,
               "band rows " + std::to_string(b.y0) + ".." + std::to_string(b.y1) + " x " + std::to_string(b.x0) + ".." +
                   std::to_string(b.x1) + " are not full-width rows of the task below the last band");
    below = b.y1;
    if (settings_.traversal == Traversal::rays) {  // per pixel: nothing to share
      k += impl_->rays(b, image, nullptr);
      continue;
    }
    for (int y = b.y0; y < b.y1;) {
      while (row(group + 1) <= y) {  // bands go down: a block row, once left, is not met again
        ++group;
        bw.built.assign(static_cast<std::size_t>(nx), 0);
      }
      const int gy0 = row(group), gy1 = row(group + 1), y1 = std::min(b.y1, gy1);
      for (int s = 0; s < nx; ++s) {
        BlockShaft& bs = bw.blocks[static_cast<std::size_t>(s)];
        if (y == gy0 && y1 == gy1) {  // the band covers the block (a task in one band): a plain sweep
          k += impl_->sweep({col(s), gy0, col(s + 1), gy1}, image, nullptr);
          continue;
        }
        if (!bw.built[static_cast<std::size_t>(s)]) {
          impl_->build_shaft({col(s), gy0, col(s + 1), gy1}, bw.sorted, k);
          keep_rows(*impl_, bs, bw.sorted, gy0, gy1);
          bw.built[static_cast<std::size_t>(s)] = 1;
        }
        // the band's first rows, those the band above did not ask for (while the list is made);
        // project() asks for the rest, and for the next band's first rows
        if (const int pf0 = std::max(y, bs.asked_y1), pf1 = std::min(y1, y + kPrefetchRows); pf0 < pf1)
          impl_->prefetch_pixels({col(s), pf0, col(s + 1), pf1}, image);
        list_band(*impl_, bs, y, y1, gy0);
        impl_->project({col(s), y, col(s + 1), y1}, std::span<const Vert>(bs.band.data(), bs.band_size), image, nullptr,
                       k, gy1);
        bs.asked_y1 = std::min(gy1, y1 + kPrefetchRows);
      }
      y = y1;
    }
  }
  return k;
}

}  // namespace parz::sweep
