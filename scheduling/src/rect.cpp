#include "parz/scheduling/rect.hpp"

#include <algorithm>
#include <charconv>

#include "parz/base/error.hpp"
#include "parz/base/text.hpp"

namespace parz::sched {

std::string to_string(const Rect& r) {
  return "[" + std::to_string(r.x0) + "," + std::to_string(r.y0) + "," + std::to_string(r.x1) + "," +
         std::to_string(r.y1) + ")";
}

TileSpec TileSpec::by_count(int columns, int rows) {
  if (columns < 1 || rows < 1)
    throw UsageError("tile grid " + std::to_string(columns) + "x" + std::to_string(rows) +
                     ": columns and rows must be >= 1");
  return {Kind::count, columns, rows};
}

TileSpec TileSpec::by_size(int width, int height) {
  if (width < 1 || height < 1)
    throw UsageError("tile size " + std::to_string(width) + "x" + std::to_string(height) +
                     ": width and height must be >= 1 pixel");
  return {Kind::size, width, height};
}

TileSpec TileSpec::parse(std::string_view text, Kind kind) {
  const auto x = text.find('x');
  auto num = [&](std::string_view part, int& out) {
    const auto [p, ec] = std::from_chars(part.data(), part.data() + part.size(), out);
    return ec == std::errc() && p == part.data() + part.size() && !part.empty();
  };
  int a = 0, b = 0;
  if (x == std::string_view::npos || !num(text.substr(0, x), a) || !num(text.substr(x + 1), b))
    throw UsageError("'" + short_text(text, 80) + "' is not of the form AxB (e.g. 4x4)");
  return kind == Kind::count ? by_count(a, b) : by_size(a, b);
}

TileSpec TileSpec::from_text(std::string_view text) {
  try {
    if (text.rfind("tile:", 0) == 0) return parse(text.substr(5), Kind::size);
    if (text.size() > 2 && text.substr(text.size() - 2) == "px")
      return parse(text.substr(0, text.size() - 2), Kind::size);
    return parse(text, Kind::count);
  } catch (const UsageError& e) {
    throw UsageError(std::string(e.what()) +
                     "; a tiling is CxR (a grid, e.g. 8x8), WxHpx or tile:WxH (tiles of W x H pixels, e.g. 64x64px)");
  }
}

std::string TileSpec::str() const {
  return std::to_string(a) + "x" + std::to_string(b) + (kind == Kind::size ? "px" : "");
}

std::vector<Rect> make_fitting_tiles(int width, int height, const TileSpec& spec) {
  if (spec.kind == TileSpec::Kind::count && width > 0 && height > 0 && (spec.a > width || spec.b > height))
    throw TileGridError("tile grid " + spec.str() + " on a " + std::to_string(width) + "x" + std::to_string(height) +
                        " image: more tile " +
                        (spec.a > width ? "columns than pixels across" : "rows than pixels down") + " (at most " +
                        std::to_string(width) + "x" + std::to_string(height) + ")");
  return make_tiles(width, height, spec);
}

std::vector<Rect> make_tiles(int width, int height, const TileSpec& spec) {
  PARZ_CHECK(width >= 0 && height >= 0,
             "image size " + std::to_string(width) + "x" + std::to_string(height) + " is negative");
  std::vector<int> xs, ys;
  if (spec.kind == TileSpec::Kind::count) {
    // More columns than pixels gives one column per pixel (the rest are empty and dropped):
    // the same tiles as `width` columns, so build those, in time and memory bounded by the image.
    const int a = std::max(1, std::min(spec.a, width)), b = std::max(1, std::min(spec.b, height));
    for (int i = 0; i <= a; ++i) xs.push_back(static_cast<int>(std::int64_t{i} * width / a));
    for (int j = 0; j <= b; ++j) ys.push_back(static_cast<int>(std::int64_t{j} * height / b));
  } else {
    for (int x = 0; x < width; x += spec.a) xs.push_back(x);
    xs.push_back(width);
    for (int y = 0; y < height; y += spec.b) ys.push_back(y);
    ys.push_back(height);
  }
  std::vector<Rect> tiles;
  for (std::size_t j = 0; j + 1 < ys.size(); ++j)
    for (std::size_t i = 0; i + 1 < xs.size(); ++i) {
      const Rect r{xs[i], ys[j], xs[i + 1], ys[j + 1]};
      if (!r.empty()) tiles.push_back(r);
    }
  return tiles;
}

}  // namespace parz::sched
