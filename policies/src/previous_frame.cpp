// previous-frame: the tiles of this frame priced by what they took in the previous one (an
// animation or a camera orbit changes little from frame to frame), the expensive ones cut
// into row pieces before the frame starts, and the pieces taken longest first (LPT list
// scheduling). The first frame, or one whose tiling changed, is priced by the renderer's
// cost estimates (the tile area without them). No anchor in the literature: the thesis's
// future work asked for a scheduling that follows uneven data; frame-to-frame coherence is
// what an interactive renderer has for free.
//
// How finely to cut is planned, not fixed: cutting shortens the longest piece but every piece
// of a cut tile repeats part of its neighbours' set-up (its shaft reaches past its rows),
// priced as overhead_rows rows' worth of that tile's cost. The policy tries caps on a piece's cost of
// 1, 1/2, 1/4, ... down to max_share of a worker's mean share (and no cut at all), lays each
// candidate's pieces out by LPT on P workers, and keeps the one with the smallest predicted
// makespan (the fewer pieces on a tie). So at few workers it cuts nothing and is LPT on
// measured costs; at many it cuts only as far as the set-up it repeats pays off.
//
// The measured time of every piece is kept with its rows, so the next frame knows where in a
// tile the cost lies and cuts it into pieces of equal measured cost; the redundant work a
// split causes is part of what was measured.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <numeric>
#include <queue>

#include "infos.hpp"

namespace parz::policies {
namespace {

class PreviousFramePolicy final : public sched::Policy {
 public:
  PreviousFramePolicy(double max_share, int min_rows, double overhead_rows, double tile_trust)
      : max_share_(max_share), min_rows_(min_rows), overhead_rows_(overhead_rows), tile_trust_(tile_trust) {}
  std::string name() const override { return "previous-frame"; }
  std::string params() const override {
    char buf[128];
    std::snprintf(buf, sizeof buf, "max_share=%g,min_rows=%d,overhead_rows=%g,tile_trust=%g", max_share_, min_rows_,
                  overhead_rows_, tile_trust_);
    return buf;
  }

  void run(sched::FrameContext& ctx) override {
    const auto tiles = ctx.tiles();
    const bool have_history = !history_.empty() && last_tiles_.size() == tiles.size() &&
                              std::equal(tiles.begin(), tiles.end(), last_tiles_.begin());
    // Each tile's cost as row segments: measured pieces from the last frame, else one segment
    // priced by the renderer's estimate (or the tile's area).
    std::vector<std::vector<Segment>> segs(tiles.size());
    const auto& est = ctx.cost_estimates();
    const bool have_est = est.size() == tiles.size();
    if (have_history) {
      segs = history_;
    } else {
      for (std::size_t i = 0; i < tiles.size(); ++i)
        segs[i] = {{tiles[i].y0, tiles[i].y1, have_est ? est[i] : static_cast<double>(tiles[i].area())}};
    }
    std::vector<double> cost(tiles.size(), 0.0);
    for (std::size_t i = 0; i < tiles.size(); ++i)
      for (const auto& g : segs[i]) cost[i] += g.cost;
    // The camera may have moved since: where this frame's estimates exist, a tile's price is
    // its estimate now times what its estimate missed by last frame (measured / estimated,
    // kept within 4x of the frame-wide ratio, and shrunk towards it), its rows distributed as
    // measured.
    if (have_history && have_est && last_est_.size() == tiles.size()) {
      const double m_sum = std::accumulate(cost.begin(), cost.end(), 0.0);
      const double e_sum = std::accumulate(last_est_.begin(), last_est_.end(), 0.0);
      if (m_sum > 0 && e_sum > 0) {
        const double g = m_sum / e_sum;
        for (std::size_t i = 0; i < tiles.size(); ++i) {
          // the tile's own ratio moves with the camera: trusted to the power tile_trust,
          // the rest taken from the frame-wide one (0: frame-wide only, 1: the tile's own)
          const double own = last_est_[i] > 0 ? std::clamp(cost[i] / last_est_[i], g / 4, 4 * g) : g;
          const double ratio = g * std::pow(own / g, tile_trust_);
          const double now = est[i] * ratio;
          if (cost[i] > 0) {
            for (auto& sg : segs[i]) sg.cost *= now / cost[i];
          } else {
            segs[i] = {{tiles[i].y0, tiles[i].y1, now}};
          }
          cost[i] = now;
        }
      }
    }

    // Pieces for a cap on a piece's predicted cost: a tile costing more is cut into k row
    // pieces of equal predicted cost (the cost spread evenly over the rows of each measured
    // segment), none thinner than min_rows; each piece of a cut tile, the first too, is priced
    // with overhead_rows rows' worth of its tile's mean row cost on top (the set-up a piece
    // repeats from the rows around it).
    const double total = std::accumulate(cost.begin(), cost.end(), 0.0);
    const double share = total / ctx.threads();
    struct Piece {
      sched::Rect rect;
      std::size_t tile;
      double cost;      // measured (or estimated) cost of its rows
      double planned;   // cost plus the set-up it repeats: what the plan lays out
    };
    auto cut = [&](double cap) {
      std::vector<Piece> out;
      for (std::size_t i = 0; i < tiles.size(); ++i) {
        const sched::Rect& t = tiles[i];
        int k = cap > 0 && cost[i] > cap ? static_cast<int>(std::ceil(cost[i] / cap)) : 1;
        k = std::max(1, std::min(k, t.height() / std::max(1, min_rows_)));
        const double extra = k > 1 ? overhead_rows_ * cost[i] / std::max(1, t.height()) : 0.0;
        int y = t.y0;
        double before = 0;  // predicted cost of rows [t.y0, y)
        for (int p = 1; p <= k; ++p) {
          int y1 = t.y1;
          if (p < k) y1 = std::clamp(row_at(segs[i], cost[i] * p / k), y + min_rows_, t.y1 - (k - p) * min_rows_);
          const double upto = cost_below(segs[i], y1);
          out.push_back({{t.x0, y, t.x1, y1}, i, upto - before, upto - before + extra});
          before = upto;
          y = y1;
        }
      }
      std::stable_sort(out.begin(), out.end(), [](const Piece& a, const Piece& b) { return a.planned > b.planned; });
      return out;
    };
    // LPT on P workers: each piece, longest first, to the least loaded worker
    auto lpt_makespan = [&](const std::vector<Piece>& ps) {
      std::priority_queue<double, std::vector<double>, std::greater<>> load;
      for (int w = 0; w < ctx.threads(); ++w) load.push(0.0);
      double mk = 0;
      for (const auto& p : ps) {
        const double l = load.top() + p.planned;
        load.pop();
        load.push(l);
        mk = std::max(mk, l);
      }
      return mk;
    };
    std::vector<Piece> pieces = cut(0);  // no cut
    double best = lpt_makespan(pieces);
    for (double f = 1; f >= max_share_ * (1 - 1e-12) && ctx.threads() > 1; f *= 0.5) {
      auto cand = cut(f * share);
      const double mk = lpt_makespan(cand);
      if (mk < best * (1 - 1e-9)) {  // the coarser plan on a tie
        best = mk;
        pieces = std::move(cand);
      }
    }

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
    last_est_ = have_est ? est : std::vector<double>{};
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
  double overhead_rows_;
  double tile_trust_;
  std::vector<std::vector<Segment>> history_;  // per tile, its pieces' measured times in the last complete frame
  std::vector<sched::Rect> last_tiles_;        // the tiling that history_ belongs to
  std::vector<double> last_est_;               // the renderer's estimates of that frame's tiles
};

}  // namespace

sched::PolicyInfo detail::previous_frame_info() {
  return {"previous-frame",
          "tiles priced by the previous frame's measured times (the first frame by the renderer's estimates), "
          "corrected by this frame's estimates where the camera moved, cut into row pieces up front as finely as "
          "an LPT plan of the pieces says pays off, taken longest first",
          {{"max_share", sched::ParamType::real, 0.0625, 0.001, 1e6,
            "finest cut the plan considers: a piece's cost down to this fraction of a worker's mean share"},
           {"min_rows", sched::ParamType::integer, 4, 1, 1 << 16, "smallest piece height in rows"},
           {"overhead_rows", sched::ParamType::real, 2.0, 0.0, 1e6,
            "set-up a cut piece repeats, in rows' worth of its tile's mean row cost (the plan's price of a cut)"},
           {"tile_trust", sched::ParamType::real, 0.5, 0.0, 1.0,
            "weight of a tile's own measured/estimated ratio against the frame-wide one (geometric)"}},
          "a row piece of a tile (at least min_rows rows); a tile is cut only before the frame starts",
          "no: the order is fixed by the costs, the worker that takes each piece is not",
          "lock-free: one atomic index into the sorted pieces; per-worker timing slots merged after the frame",
          "this project's (frame-to-frame coherence; LPT order as in priority-points); the thesis's future work",
          [](const sched::ParamValues& p) {
            return std::make_unique<PreviousFramePolicy>(p.real("max_share"), static_cast<int>(p.integer("min_rows")),
                                                         p.real("overhead_rows"), p.real("tile_trust"));
          }};
}

}  // namespace parz::policies
