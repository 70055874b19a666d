// The bands of one task sharing its shaft (issue 11 §1). A banded policy (job sharing,
// timestamp re-splitting) hands a task's rows out a band at a time; rendering each band as a
// rect of its own would walk and sort the shaft of every band again, and a band of 4 rows
// has nearly as many shaft vertices as a whole 64-row block. Here the task's blocks (the
// same 64-pixel blocks render() sweeps it in) find and sort their shaft once, when the first
// band reaches them, and every band then projects only the vertices whose faces can reach
// its rows: the shaft is bucketed by the first row a vertex reaches (strips of kStrip rows,
// each in sweep order), and a band's list is the previous band's, less the vertices that
// reach no row below it, merged with the strips it enters. Merging sublists of one sorted
// list keeps its order, so every band sweeps in the order the whole shaft had. A pixel gets
// the fragments of the faces that cross its ray, in the strict order, whichever shaft holds
// them (design §3.7): the bits are those of render() on each band.
#include "frame_impl.hpp"

namespace parz::sweep {
namespace {

constexpr int kStrip = 4;  // rows per bucket: a band enters about one strip

/// A vertex of a strip: its sweep entry and the last row it reaches.
struct StripVert {
  Vert v;
  int y1;
};

/// One block's shaft, bucketed, and the list of the band going down it.
struct BlockShaft {
  std::vector<std::vector<StripVert>> strips;  // by the first row reached; each in sweep order
  int nstrips = 0;
  std::vector<Vert> live_v;  // the current band's vertices, in sweep order
  std::vector<int> live_y1;
  int next_strip = 0;  // the first strip not merged into live yet
  int asked_y1 = 0;    // the rows above it have had their output lines asked for (prefetch_pixels)
};

/// The shafts of one row of a task's blocks, kept while bands go down that row.
struct BandWorkspace {
  std::vector<BlockShaft> blocks;
  std::vector<std::uint8_t> built;
  std::vector<Vert> sorted, tmp_v;
  std::vector<int> tmp_y1;
};
BandWorkspace& band_workspace() {
  thread_local BandWorkspace ws;
  return ws;
}

}  // namespace

RowSpan Frame::Impl::row_span(std::int64_t key) const {
  std::int64_t vi[3];
  unpack_vertex(static_cast<std::uint64_t>(key) >> 3, vi);
  // the same bounds sweep.cpp tests each face against, so no face that would reach a pixel
  // of a band is left out of its list
  if (!cam.perspective()) return row_span_ortho(key);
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

/// Bucket the sorted shaft of block rows [gy0, gy1) by the first row each vertex reaches, in
/// one pass (stable: each strip keeps the sweep order); vertices that reach none of those
/// rows are dropped.
void bucket(const Frame::Impl& f, BlockShaft& b, const std::vector<Vert>& sorted, int gy0, int gy1) {
  b.nstrips = (gy1 - gy0 + kStrip - 1) / kStrip;
  if (b.strips.size() < static_cast<std::size_t>(b.nstrips)) b.strips.resize(static_cast<std::size_t>(b.nstrips));
  for (int s = 0; s < b.nstrips; ++s) b.strips[static_cast<std::size_t>(s)].clear();
  const bool ortho = !f.cam.perspective();
  for (const Vert& v : sorted) {
    const RowSpan r = ortho ? f.row_span_ortho(v.second) : f.row_span(v.second);
    if (!(r.y0 <= r.y1 && r.y1 >= gy0 && r.y0 < gy1)) continue;
    b.strips[static_cast<std::size_t>((std::max(r.y0, gy0) - gy0) / kStrip)].push_back({v, r.y1});
  }
  b.live_v.clear();
  b.live_y1.clear();
  b.next_strip = 0;
  b.asked_y1 = gy0;
}

/// Make b's list that of the band from row y0 to strip `last`: drop the vertices that reach
/// no row from y0 on, merge in the strips up to `last` (dropping in the first merge's pass).
void advance(BlockShaft& b, int y0, int last, BandWorkspace& ws) {
  bool dropped = false;
  for (; b.next_strip <= last; ++b.next_strip) {
    const auto& strip = b.strips[static_cast<std::size_t>(b.next_strip)];
    if (strip.empty()) continue;
    const int keep_from = dropped ? std::numeric_limits<int>::min() : y0;
    ws.tmp_v.resize(b.live_v.size() + strip.size());
    ws.tmp_y1.resize(ws.tmp_v.size());
    std::size_t i = 0, j = 0, o = 0;
    const std::size_t n = b.live_v.size(), m = strip.size();
    while (i < n && j < m) {  // the keys are distinct: a strict merge
      if (b.live_v[i] < strip[j].v) {
        if (b.live_y1[i] >= keep_from) ws.tmp_v[o] = b.live_v[i], ws.tmp_y1[o++] = b.live_y1[i];
        ++i;
      } else {
        ws.tmp_v[o] = strip[j].v;
        ws.tmp_y1[o++] = strip[j++].y1;
      }
    }
    for (; i < n; ++i)
      if (b.live_y1[i] >= keep_from) ws.tmp_v[o] = b.live_v[i], ws.tmp_y1[o++] = b.live_y1[i];
    for (; j < m; ++j, ++o) ws.tmp_v[o] = strip[j].v, ws.tmp_y1[o] = strip[j].y1;
    ws.tmp_v.resize(o);
    ws.tmp_y1.resize(o);
    b.live_v.swap(ws.tmp_v);
    b.live_y1.swap(ws.tmp_y1);
    dropped = true;
  }
  if (dropped) return;
  std::size_t o = 0;
  for (std::size_t i = 0; i < b.live_v.size(); ++i)
    if (b.live_y1[i] >= y0) b.live_v[o] = b.live_v[i], b.live_y1[o++] = b.live_y1[i];
  b.live_v.resize(o);
  b.live_y1.resize(o);
}

}  // namespace

SweepCounters Frame::render_bands(const PixelRect& task, Image& image, const BandFeed& next) const {
  check_rect(task, image, *cam_);
  SweepCounters k;
  const int w = task.width(), h = task.height();
  const int nx = std::max(1, (w + kBlockPixels - 1) / kBlockPixels), ny = std::max(1, (h + kBlockPixels - 1) / kBlockPixels);
  auto col = [&](int i) { return task.x0 + static_cast<int>(static_cast<std::int64_t>(w) * i / nx); };
  auto row = [&](int j) { return task.y0 + static_cast<int>(static_cast<std::int64_t>(h) * j / ny); };
  BandWorkspace& bw = band_workspace();
  if (bw.blocks.size() < static_cast<std::size_t>(nx)) bw.blocks.resize(static_cast<std::size_t>(nx));
  bw.built.assign(static_cast<std::size_t>(nx), 0);
  int group = 0, below = task.y0;  // the block row whose shafts bw holds; where the last band ended
  while (const auto band = next()) {
    const PixelRect& b = *band;
    if (b.x0 != task.x0 || b.x1 != task.x1 || b.y0 < below || b.y1 > task.y1 || b.y0 > b.y1)
      throw std::invalid_argument("band rows " + std::to_string(b.y0) + ".." + std::to_string(b.y1) + " x " +
                                  std::to_string(b.x0) + ".." + std::to_string(b.x1) +
                                  " are not full-width rows of the task below the last band");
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
          bucket(*impl_, bs, bw.sorted, gy0, gy1);
          bw.built[static_cast<std::size_t>(s)] = 1;
        }
        // the band's first rows, those the band above did not ask for (while the list is merged);
        // project() asks for the rest, and for the next band's first rows
        if (const int pf0 = std::max(y, bs.asked_y1), pf1 = std::min(y1, y + kPrefetchRows); pf0 < pf1)
          impl_->prefetch_pixels({col(s), pf0, col(s + 1), pf1}, image);
        advance(bs, y, (y1 - 1 - gy0) / kStrip, bw);
        impl_->project({col(s), y, col(s + 1), y1}, bs.live_v, image, nullptr, k, gy1);
        bs.asked_y1 = std::min(gy1, y1 + kPrefetchRows);
      }
      y = y1;
    }
  }
  return k;
}

}  // namespace parz::sweep
