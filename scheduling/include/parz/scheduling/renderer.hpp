// The only thing a tile renderer implements. The framework calls render()/render_bands()
// concurrently from several worker threads, always on disjoint rects: an implementation must
// be safe under that contract (write only the pixels of the rect it is given).
#pragma once
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "parz/scheduling/rect.hpp"

namespace parz::sched {

/// Work counters of one rendered rect (design §3.4); a renderer fills what it can.
struct Counters {
  std::uint64_t points = 0;  ///< vertices swept
  std::uint64_t faces = 0;   ///< faces projected
  std::uint64_t fragments = 0;
  std::uint64_t segments = 0;          ///< segments integrated
  std::uint64_t early_terminated = 0;  ///< pixels stopped by early termination
  Counters& operator+=(const Counters& o) {
    points += o.points;
    faces += o.faces;
    fragments += o.fragments;
    segments += o.segments;
    early_terminated += o.early_terminated;
    return *this;
  }
  friend bool operator==(const Counters&, const Counters&) = default;
};

/// Hands a renderer the row bands of one task, one at a time. Provided by the framework;
/// used only by the thread that received it, inside render_bands.
class BandSource {
 public:
  virtual ~BandSource() = default;
  /// The next band (rows of the task's rect, top to bottom), or nullopt when the policy has
  /// stopped the task (time stamp passed, rows given away, frame cancelled) or it is done.
  virtual std::optional<Rect> next_band() = 0;
};

class TileRenderer {
 public:
  virtual ~TileRenderer() = default;
  /// Render every pixel of `rect`. Called concurrently for disjoint rects.
  virtual Counters render(const Rect& rect) = 0;
  /// Render the bands `bands` hands out, all inside `rect`, stopping when it returns nullopt.
  /// The default renders each band with render(); override to share set-up across bands.
  virtual Counters render_bands(const Rect& rect, BandSource& bands) {
    (void)rect;
    Counters c;
    while (auto band = bands.next_band()) c += render(*band);
    return c;
  }
  /// Cost estimates (e.g. points that project into each rect) for all rects at once, in the
  /// same order; empty when the renderer has none. Called once per frame before rendering,
  /// from one thread.
  virtual std::vector<double> estimate_costs(std::span<const Rect> rects) {
    (void)rects;
    return {};
  }
};

}  // namespace parz::sched
