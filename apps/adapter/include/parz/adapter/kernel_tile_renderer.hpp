// The edge between the kernel and the scheduling framework: makes a parz::sweep::Frame a
// parz::sched::TileRenderer. Neither core module includes the other; only this small target
// (used by apps, bench and tests) sees both. Thread-safety: as Frame::render — concurrent
// calls on disjoint rects of the same image.
#pragma once
#include "parz/scheduling/renderer.hpp"
#include "parz/sweep/kernel.hpp"

namespace parz::adapter {

inline sweep::PixelRect to_pixel_rect(const sched::Rect& r) { return {r.x0, r.y0, r.x1, r.y1}; }

inline sched::Counters to_counters(const sweep::SweepCounters& k) {
  sched::Counters c;
  c.points = k.points;
  c.faces = k.faces;
  c.fragments = k.fragments;
  c.segments = k.segments;
  c.early_terminated = k.early_terminated;
  return c;
}

class KernelTileRenderer final : public sched::TileRenderer {
 public:
  KernelTileRenderer(const sweep::Frame& frame, sweep::Image& image) : frame_(frame), image_(image) {}
  sched::Counters render(const sched::Rect& rect) override {
    return to_counters(frame_.render(to_pixel_rect(rect), image_));
  }
  /// The bands of one task share its shaft (Frame::render_bands): same bits as render() per band.
  sched::Counters render_bands(const sched::Rect& rect, sched::BandSource& bands) override {
    return to_counters(frame_.render_bands(to_pixel_rect(rect), image_, [&bands]() -> std::optional<sweep::PixelRect> {
      const auto b = bands.next_band();
      if (!b) return std::nullopt;
      return to_pixel_rect(*b);
    }));
  }
  std::vector<double> estimate_costs(std::span<const sched::Rect> rects) override {
    std::vector<sweep::PixelRect> p;
    p.reserve(rects.size());
    for (const auto& r : rects) p.push_back(to_pixel_rect(r));
    return frame_.estimate_points(p);
  }

 private:
  const sweep::Frame& frame_;
  sweep::Image& image_;
};

}  // namespace parz::adapter
