#include "synthetic.hpp"

#include <chrono>
#include <stdexcept>
#include <thread>

namespace parz::test {

std::string to_string(CostShape s) {
  switch (s) {
    case CostShape::uniform: return "uniform";
    case CostShape::skewed: return "skewed";
    case CostShape::random: return "random";
  }
  return "?";
}

std::uint64_t mix64(std::uint64_t x) {  // splitmix64 finaliser
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

namespace {
std::atomic<std::uint64_t> g_sink{0};  // keeps the spin loop from being optimised away
void spin(std::uint64_t units) {
  std::uint64_t acc = 0;
  for (std::uint64_t i = 0; i < units; ++i) acc = mix64(acc + i);
  g_sink.store(acc, std::memory_order_relaxed);
}
std::uint64_t rect_key(std::uint64_t seed, const sched::Rect& r) {
  return mix64(seed ^ mix64((std::uint64_t(r.x0) << 48) ^ (std::uint64_t(r.y0) << 32) ^ (std::uint64_t(r.x1) << 16) ^
                            std::uint64_t(r.y1)));
}
}  // namespace

SyntheticRenderer::SyntheticRenderer(int width, int height, CostShape shape, std::uint64_t seed, sched::Rect hot)
    : w_(width),
      h_(height),
      seed_(seed),
      cost_(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), 1),
      visits_(new std::atomic<int>[static_cast<std::size_t>(width) * static_cast<std::size_t>(height)]) {
  reset_visits();
  if (shape == CostShape::random)
    for (std::size_t i = 0; i < cost_.size(); ++i) cost_[i] = static_cast<std::uint32_t>(mix64(seed ^ i) % 8);
  if (shape == CostShape::skewed && !hot.empty()) {
    const std::int64_t rest = static_cast<std::int64_t>(cost_.size()) - hot.area();
    // hot area carries 9x the rest: 90% of the work
    const auto per = static_cast<std::uint32_t>(std::max<std::int64_t>(1, (9 * rest + hot.area() - 1) / hot.area()));
    for (int y = hot.y0; y < hot.y1; ++y)
      for (int x = hot.x0; x < hot.x1; ++x) cost_[static_cast<std::size_t>(y) * w_ + x] = per;
  }
}

void SyntheticRenderer::reset_visits() {
  for (std::size_t i = 0; i < static_cast<std::size_t>(w_) * h_; ++i) visits_[i].store(0);
}

double SyntheticRenderer::total_cost() const {
  double s = 0;
  for (auto c : cost_) s += c;
  return s;
}

sched::Counters SyntheticRenderer::render(const sched::Rect& rect) {
  const std::uint64_t call = calls_.fetch_add(1) + 1;
  active_.fetch_add(1);
  struct Leave {
    std::atomic<int>& a;
    ~Leave() { a.fetch_sub(1); }
  } leave{active_};
  if (throw_on_ != 0 && call == throw_on_)
    throw std::runtime_error("synthetic failure on call " + std::to_string(call) + " at rect " +
                             sched::to_string(rect));
  if (rect.x0 < 0 || rect.y0 < 0 || rect.x1 > w_ || rect.y1 > h_)
    throw std::logic_error("rect " + sched::to_string(rect) + " outside the image");
  std::uint64_t units = 0;
  for (int y = rect.y0; y < rect.y1; ++y)
    for (int x = rect.x0; x < rect.x1; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w_ + x;
      visits_[i].fetch_add(1, std::memory_order_relaxed);
      units += cost_[i];
    }
  if (sleep_ns_ > 0)
    std::this_thread::sleep_for(
        std::chrono::nanoseconds(static_cast<std::int64_t>(sleep_ns_ * static_cast<double>(units))));
  else spin(units);
  if (delay_us_ > 0) {
    const auto us = static_cast<int>(rect_key(seed_, rect) % static_cast<std::uint64_t>(delay_us_ + 1));
    const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(us);
    while (std::chrono::steady_clock::now() < until) std::this_thread::yield();
  }
  sched::Counters c;
  c.points = units;
  c.fragments = static_cast<std::uint64_t>(rect.area());
  return c;
}

std::vector<double> SyntheticRenderer::estimate_costs(std::span<const sched::Rect> rects) {
  std::vector<double> out;
  for (const auto& r : rects) {
    double s = 0;
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x) s += cost_[static_cast<std::size_t>(y) * w_ + x];
    out.push_back(s);
  }
  return out;
}

std::string SyntheticRenderer::check_exactly_once() const {
  for (int y = 0; y < h_; ++y)
    for (int x = 0; x < w_; ++x)
      if (visits(x, y) != 1)
        return "pixel (" + std::to_string(x) + "," + std::to_string(y) + ") rendered " + std::to_string(visits(x, y)) +
               " times";
  return {};
}

}  // namespace parz::test
