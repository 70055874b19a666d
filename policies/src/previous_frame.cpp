// previous-frame: the tiles of this frame priced by what they took in the previous one (an
// animation or a camera orbit changes little from frame to frame), the expensive ones cut
// into row pieces before the frame starts, and the pieces taken longest first (LPT list
// scheduling). The first frame, or one whose tiling changed, is priced by the renderer's
// cost estimates (the tile area without them). No anchor in the literature: the thesis's
// future work asked for a scheduling that follows uneven data; frame-to-frame coherence is
// what an interactive renderer has for free.
//
// The measured time of every piece is kept with its rows, so the next frame knows where in a
// tile the cost lies and cuts it into pieces of equal measured cost; the redundant work a
// split causes is part of what was measured.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <numeric>

#include "infos.hpp"

namespace parz::policies {
namespace {

class PreviousFramePolicy final : public sched::Policy {
 public:
  PreviousFramePolicy(double max_share, int min_rows) : max_share_(max_share), min_rows_(min_rows) {}
  std::string name() const override { return "previous-frame"; }
  std::string params() const override {
    char buf[64];
    std::snprintf(buf, sizeof buf, "max_share=%g,min_rows=%d", max_share_, min_rows_);
    return buf;
  }

  void run(sched::FrameContext& ctx) override {
    const auto tiles = ctx.tiles();
    const bool have_history = !history_.empty() && last_tiles_.size() == tiles.size() &&
                              std::equal(tiles.begin(), tiles.end(), last_tiles_.begin());
    // Each tile's cost as row segments: measured pieces from the last frame, else one segment
    // priced by the renderer's estimate (or the tile's area).
    std::vector<std::vector<Segment>> segs(tiles.size());
    if (have_history) {
      segs = history_;
    } else {
      const auto& est = ctx.cost_estimates();
      for (std::size_t i = 0; i < tiles.size(); ++i)
        segs[i] = {{tiles[i].y0, tiles[i].y1,
                    est.size() == tiles.size() ? est[i] : static_cast<double>(tiles[i].area())}};
    }
    std::vector<double> cost(tiles.size(), 0.0);
    for (std::size_t i = 0; i < tiles.size(); ++i)
      for (const auto& g : segs[i]) cost[i] += g.cost;

    // Pieces: a tile costing more than max_share of a worker's mean share is cut into k row
    // pieces of equal predicted cost (the cost spread evenly over the rows of each measured
    // segment), none thinner than min_rows.
    const double total = std::accumulate(cost.begin(), cost.end(), 0.0);
    const double cap = max_share_ * total / ctx.threads();
    struct Piece {
      sched::Rect rect;
      std::size_t tile;
      double cost;
    };
    std::vector<Piece> pieces;
    for (std::size_t i = 0; i < tiles.size(); ++i) {
      const sched::Rect& t = tiles[i];
      int k = cap > 0 && cost[i] > cap ? static_cast<int>(std::ceil(cost[i] / cap)) : 1;
      k = std::max(1, std::min(k, t.height() / std::max(1, min_rows_)));
      int y = t.y0;
      double before = 0;  // predicted cost of rows [t.y0, y)
      for (int p = 1; p <= k; ++p) {
        int y1 = t.y1;
        if (p < k) {
          y1 = std::clamp(row_at(segs[i], cost[i] * p / k), y + min_rows_, t.y1 - (k - p) * min_rows_);
        }
        const double upto = cost_below(segs[i], y1);
        pieces.push_back({{t.x0, y, t.x1, y1}, i, upto - before});
        before = upto;
        y = y1;
      }
    }
    std::stable_sort(pieces.begin(), pieces.end(), [](const Piece& a, const Piece& b) { return a.cost > b.cost; });

    // Each worker times its own pieces (ctx.now: virtual under simulation) into its own slot.
    std::vector<std::vector<std::pair<std::size_t, Segment>>> measured(static_cast<std::size_t>(ctx.threads()));
    std::atomic<std::size_t> next{0};
    std::atomic<bool> failed{false};
    ctx.run_workers([&](int w) {
      auto& mine = measured[static_cast<std::size_t>(w)];
      while (!ctx.cancelled()) {
        const std::size_t i = next.fetch_add(1, std::memory_order_relaxed);
        if (i >= pieces.size()) return;
        const double t0 = ctx.now();
        const auto r = ctx.run_task(w, pieces[i].rect);
        if (r.failed) failed = true;
        mine.push_back({pieces[i].tile, {pieces[i].rect.y0, pieces[i].rect.y1, ctx.now() - t0}});
      }
    });
    if (failed || ctx.cancelled()) return;  // keep the last good history
    history_.assign(tiles.size(), {});
    for (const auto& m : measured)
      for (const auto& [tile, g] : m) history_[tile].push_back(g);
    for (auto& h : history_) std::sort(h.begin(), h.end(), [](const Segment& a, const Segment& b) { return a.y0 < b.y0; });
    last_tiles_.assign(tiles.begin(), tiles.end());
  }

 private:
  struct Segment {
    int y0, y1;   // rows [y0, y1) of a tile
    double cost;  // what they took (seconds), or the estimate
  };
  /// Predicted cost of the segments' rows below row y (cost uniform within a segment).
  static double cost_below(const std::vector<Segment>& segs, int y) {
    double c = 0;
    for (const auto& g : segs) {
      if (y >= g.y1) c += g.cost;
      else if (y > g.y0) c += g.cost * (y - g.y0) / (g.y1 - g.y0);
    }
    return c;
  }
  /// The row where the cumulative predicted cost reaches `target` (rounded to the nearest row).
  static int row_at(const std::vector<Segment>& segs, double target) {
    double c = 0;
    for (const auto& g : segs) {
      if (c + g.cost >= target && g.cost > 0)
        return g.y0 + static_cast<int>(std::lround((target - c) / g.cost * (g.y1 - g.y0)));
      c += g.cost;
    }
    return segs.empty() ? 0 : segs.back().y1;
  }

  double max_share_;
  int min_rows_;
  std::vector<std::vector<Segment>> history_;  // per tile, its pieces' measured times in the last complete frame
  std::vector<sched::Rect> last_tiles_;        // the tiling that history_ belongs to
};

}  // namespace

sched::PolicyInfo detail::previous_frame_info() {
  return {"previous-frame",
          "tiles priced by the previous frame's measured times (the first frame by the renderer's estimates), "
          "expensive tiles cut into row pieces up front, taken longest first",
          {{"max_share", sched::ParamType::real, 0.5, 0.01, 1e6,
            "cut a tile whose cost exceeds this fraction of a worker's mean share of the frame"},
           {"min_rows", sched::ParamType::integer, 4, 1, 1 << 16, "smallest piece height in rows"}},
          "a row piece of a tile (at least min_rows rows); a tile is cut only before the frame starts",
          "no: the order is fixed by the costs, the worker that takes each piece is not",
          "lock-free: one atomic index into the sorted pieces; per-worker timing slots merged after the frame",
          "this project's (frame-to-frame coherence; LPT order as in priority-points); the thesis's future work",
          [](const sched::ParamValues& p) {
            return std::make_unique<PreviousFramePolicy>(p.real("max_share"), static_cast<int>(p.integer("min_rows")));
          }};
}

}  // namespace parz::policies
