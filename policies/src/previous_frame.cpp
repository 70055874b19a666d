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
// The plan costs the frame time before its workers start, so it is cheap: the tiles are
// sorted once and a cap re-sorts only the pieces it cuts (merged with the uncut tiles as one
// sort of all pieces would order them), each LPT layout stops once nothing left can raise its
// makespan, and the caps stop once a cap's work over P alone exceeds the best plan so far.
// A cap that cuts nothing more than the coarser one is the same plan and is not laid out
// again. What a frame keeps for the next is kept as the workers wrote it (two buffers in
// turn: no allocation in a steady state) and gathered tile by tile in the next frame's
// set-up, where it is counted. What each step saved: docs/policies.md, "What previous-frame's
// plan costs".
//
// The measured time of every piece is kept with its rows, so the next frame knows where in a
// tile the cost lies and cuts it into pieces of equal measured cost; the redundant work a
// split causes is part of what was measured.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <numeric>
#include <span>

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
    const bool have_history =
        last_ >= 0 && last_tiles_.size() == tiles.size() && std::equal(tiles.begin(), tiles.end(), last_tiles_.begin());
    // the last frame's measured pieces, tile by tile in row order: tile i's are
    // history[first[i] .. first[i + 1]) (one flat array, gathered here rather than after that
    // frame, so that its cost is counted as this frame's set-up)
    std::vector<std::size_t> first(tiles.size() + 1, 0);
    std::vector<Segment> history;
    if (have_history) {
      for (const auto& m : measured_[last_])
        for (const auto& [tile, g] : m) ++first[tile + 1];
      for (std::size_t i = 0; i < tiles.size(); ++i) first[i + 1] += first[i];
      history.resize(first.back());
      std::vector<std::size_t> at(first.begin(), first.end() - 1);
      for (const auto& m : measured_[last_])
        for (const auto& [tile, g] : m) history[at[tile]++] = g;
      for (std::size_t i = 0; i < tiles.size(); ++i)
        if (first[i + 1] - first[i] > 1)
          std::sort(history.begin() + static_cast<std::ptrdiff_t>(first[i]),
                    history.begin() + static_cast<std::ptrdiff_t>(first[i + 1]),
                    [](const Segment& a, const Segment& b) { return a.y0 < b.y0; });
    }
    // Each tile's cost as row segments: measured pieces from the last frame, else one segment
    // priced by the renderer's estimate (or the tile's area).
    // (a view of the last frame's segments, each tile's scaled by what the camera's move
    // changed; a tile with no measured segments gets one of its own, in `single`)
    std::vector<Priced> segs(tiles.size());
    std::vector<Segment> single(tiles.size());
    const auto& est = ctx.cost_estimates();
    const bool have_est = est.size() == tiles.size();
    if (have_history) {
      for (std::size_t i = 0; i < tiles.size(); ++i)
        segs[i] = {std::span<const Segment>(history).subspan(first[i], first[i + 1] - first[i]), 1.0};
    } else {
      for (std::size_t i = 0; i < tiles.size(); ++i) {
        single[i] = {tiles[i].y0, tiles[i].y1, have_est ? est[i] : static_cast<double>(tiles[i].area())};
        segs[i] = {{&single[i], 1}, 1.0};
      }
    }
    std::vector<double> cost(tiles.size(), 0.0);
    for (std::size_t i = 0; i < tiles.size(); ++i)
      for (const auto& g : segs[i].segs) cost[i] += g.cost;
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
          const double ratio = g * trusted(own / g);
          const double now = est[i] * ratio;
          if (cost[i] > 0) {
            segs[i].scale = now / cost[i];
          } else {
            single[i] = {tiles[i].y0, tiles[i].y1, now};
            segs[i] = {{&single[i], 1}, 1.0};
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
      double cost;     // measured (or estimated) cost of its rows
      double planned;  // cost plus the set-up it repeats: what the plan lays out
    };
    // Uncut, a tile is one piece priced at its rows' cost; in plan order (costliest first, the
    // lower tile first on a tie), sorted once: a cap changes only the tiles it cuts.
    std::vector<double> whole(tiles.size());
    for (std::size_t i = 0; i < tiles.size(); ++i) whole[i] = segs[i].cost_below(tiles[i].y1);
    std::vector<std::size_t> order(tiles.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return whole[a] > whole[b]; });
    // how many pieces a cap cuts tile i into (1: whole; a tile too thin to cut stays whole)
    auto pieces_of = [&](std::size_t i, double cap) {
      if (!(cap > 0 && cost[i] > cap)) return 1;
      const int most = tiles[i].height() / std::max(1, min_rows_);
      return std::max(1, std::min(static_cast<int>(std::ceil(cost[i] / cap)), most));
    };
    auto extra_of = [&](std::size_t i) { return overhead_rows_ * cost[i] / std::max(1, tiles[i].height()); };
    const double uncut_total = std::accumulate(whole.begin(), whole.end(), 0.0);
    // A cap's plan: the pieces of the tiles it cuts (k > 1), in plan order (planned cost first,
    // then tile, then row, so that merging them with the uncut tiles orders every piece as one
    // stable sort of all pieces, tile by tile, would), which tiles those are, and the plan's
    // planned total.
    struct Plan {
      std::vector<Piece> cuts;
      std::vector<char> is_cut;
      double total = 0;
    };
    // the plan of a cap whose pieces per tile are `ks` (pieces_of, computed once per cap)
    auto plan_for = [&](const std::vector<int>& ks) {
      Plan plan{{}, std::vector<char>(tiles.size(), 0), uncut_total};
      for (std::size_t i = 0; i < tiles.size(); ++i) {
        const int k = ks[i];
        if (k == 1) continue;
        plan.is_cut[i] = 1;
        plan.total -= whole[i];
        const sched::Rect& t = tiles[i];
        const double extra = extra_of(i);
        int y = t.y0;
        double before = 0;  // predicted cost of rows [t.y0, y)
        for (int p = 1; p <= k; ++p) {
          int y1 = t.y1;
          if (p < k) y1 = std::clamp(segs[i].row_at(cost[i] * p / k), y + min_rows_, t.y1 - (k - p) * min_rows_);
          const double upto = segs[i].cost_below(y1);
          plan.cuts.push_back({{t.x0, y, t.x1, y1}, i, upto - before, upto - before + extra});
          plan.total += upto - before + extra;
          before = upto;
          y = y1;
        }
      }
      std::stable_sort(plan.cuts.begin(), plan.cuts.end(),
                       [](const Piece& a, const Piece& b) { return a.planned > b.planned; });
      return plan;
    };
    // Visits a plan's pieces in order: the cut pieces merged with the uncut tiles. A cut piece
    // and an uncut tile of equal planned cost go lower tile first (the pieces of one tile are
    // consecutive in its rows, and stable_sort above kept them in that order). visit returns
    // false to stop.
    auto for_each_piece = [&](const Plan& plan, auto&& visit) {
      const auto& cuts = plan.cuts;
      std::size_t c = 0;
      for (const std::size_t i : order) {
        if (plan.is_cut[i]) continue;
        while (c < cuts.size() && (cuts[c].planned > whole[i] || (cuts[c].planned == whole[i] && cuts[c].tile < i)))
          if (!visit(cuts[c++])) return;
        if (!visit(Piece{tiles[i], i, whole[i], whole[i]})) return;
      }
      while (c < cuts.size())
        if (!visit(cuts[c++])) return;
    };
    // LPT on P workers: each piece, longest first, to the least loaded worker. It stops once
    // the least loaded worker plus all that is left fits under the makespan so far: a worker
    // given a piece later is the least loaded then, at most the least loaded now plus what was
    // handed out in between, so no later piece can raise the makespan (a small relative margin
    // keeps floating-point rounding from deciding it).
    std::vector<double> heap;
    auto lpt_makespan = [&](const Plan& plan) {
      heap.assign(static_cast<std::size_t>(ctx.threads()), 0.0);  // a min-heap of worker loads
      double left = plan.total, mk = 0;
      for_each_piece(plan, [&](const Piece& p) {
        std::pop_heap(heap.begin(), heap.end(), std::greater<>{});
        heap.back() += p.planned;
        mk = std::max(mk, heap.back());
        std::push_heap(heap.begin(), heap.end(), std::greater<>{});
        left -= p.planned;
        return heap.front() + left >= mk * (1 - 1e-9);
      });
      return mk;
    };
    std::vector<int> ks(tiles.size(), 1);
    Plan best_plan = plan_for(ks);  // no cut
    double best = lpt_makespan(best_plan);
    for (double f = 1; f >= max_share_ * (1 - 1e-12) && ctx.threads() > 1; f *= 0.5) {
      const double cap = f * share;
      // no plan beats its work over P, and a finer cap only adds work: once that bound is
      // past the best plan's makespan, no finer cap can win (and its pieces are never built)
      double work = uncut_total;
      bool same = true;  // the cap cuts what the coarser one did: the same plan, already laid out
      for (std::size_t i = 0; i < tiles.size(); ++i) {
        const int k = pieces_of(i, cap);
        same = same && k == ks[i];
        if ((ks[i] = k) > 1) work += k * extra_of(i);
      }
      if (work / ctx.threads() * (1 - 1e-9) >= best) break;
      if (same) continue;
      Plan plan = plan_for(ks);
      const double mk = lpt_makespan(plan);
      if (mk < best * (1 - 1e-9)) best = mk, best_plan = std::move(plan);  // the coarser plan on a tie
    }
    std::vector<Piece> pieces;
    pieces.reserve(tiles.size() + best_plan.cuts.size());
    for_each_piece(best_plan, [&](const Piece& p) {
      pieces.push_back(p);
      return true;
    });

    // Each worker times its own pieces (ctx.now: virtual under simulation) into its own slot.
    // into the buffer the last frame did not fill, its vectors emptied (their memory kept: a
    // steady state allocates and frees nothing here)
    const int cur = last_ == 0 ? 1 : 0;
    auto& measured = measured_[cur];
    measured.resize(static_cast<std::size_t>(ctx.threads()));
    for (auto& m : measured) m.clear();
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
    // what the frame leaves the next, kept as it is (the next frame's set-up gathers it)
    last_ = cur;
    if (!have_history) last_tiles_.assign(tiles.begin(), tiles.end());  // (with a history, they are equal)
    if (have_est) last_est_.assign(est.begin(), est.end());
    else last_est_.clear();
  }

 private:
  struct Segment {
    int y0, y1;   // rows [y0, y1) of a tile
    double cost;  // what they took (seconds), or the estimate
  };
  /// A tile's segments, each cost times `scale`: the rows' predicted cost, uniform within a
  /// segment.
  struct Priced {
    std::span<const Segment> segs;
    double scale = 1;
    /// Predicted cost of the rows below row y.
    double cost_below(int y) const {
      double c = 0;
      for (const auto& g : segs) {
        const double gc = g.cost * scale;
        if (y >= g.y1) c += gc;
        else if (y > g.y0) c += gc * (y - g.y0) / (g.y1 - g.y0);
      }
      return c;
    }
    /// The row where the cumulative predicted cost reaches `target` (rounded to the nearest row).
    int row_at(double target) const {
      double c = 0;
      for (const auto& g : segs) {
        const double gc = g.cost * scale;
        if (c + gc >= target && gc > 0) return g.y0 + static_cast<int>(std::lround((target - c) / gc * (g.y1 - g.y0)));
        c += gc;
      }
      return segs.empty() ? 0 : segs.back().y1;
    }
  };

  /// x^tile_trust, with the common exponents exact and without a pow() per tile (the default
  /// 0.5 is a square root: pow took about a fifth of the plan at 1600 tiles).
  double trusted(double x) const {
    if (tile_trust_ == 0.5) return std::sqrt(x);
    if (tile_trust_ == 1) return x;
    if (tile_trust_ == 0) return 1;
    return std::pow(x, tile_trust_);
  }

  double max_share_;
  int min_rows_;
  double overhead_rows_;
  double tile_trust_;
  // per worker, the (tile, rows and time) of each piece it rendered: measured_[last_] in the
  // last complete frame (last_ -1: none yet), the other buffer the frame being rendered
  std::vector<std::vector<std::pair<std::size_t, Segment>>> measured_[2];
  int last_ = -1;
  std::vector<sched::Rect> last_tiles_;  // the tiling measured_[last_] belongs to
  std::vector<double> last_est_;         // the renderer's estimates of that frame's tiles
};

}  // namespace

sched::PolicyInfo detail::previous_frame_info() {
  return {
      "previous-frame",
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
      "lock-free: one atomic index into the sorted pieces; per-worker timing slots, gathered by the next frame's plan",
      "this project's (frame-to-frame coherence; LPT order as in priority-points); the thesis's future work",
      [](const sched::ParamValues& p) {
        return std::make_unique<PreviousFramePolicy>(p.real("max_share"), static_cast<int>(p.integer("min_rows")),
                                                     p.real("overhead_rows"), p.real("tile_trust"));
      },
      {.keeps_state = true, .stress = {}}};
}

}  // namespace parz::policies
