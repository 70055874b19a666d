// Half-open pixel rectangles and tile grids. Pure values and functions: thread-safe.
// A frame is a set of disjoint rects covering the image; make_tiles never returns an empty rect.
#pragma once
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "parz/base/error.hpp"

namespace parz::sched {

/// Pixels [x0, x1) x [y0, y1); row 0 is the top of the image.
struct Rect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int width() const { return x1 - x0; }
  int height() const { return y1 - y0; }
  std::int64_t area() const { return empty() ? 0 : std::int64_t{width()} * height(); }
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  /// Rows [ya, yb) of this rect.
  Rect rows(int ya, int yb) const { return {x0, ya, x1, yb}; }
  friend bool operator==(const Rect&, const Rect&) = default;
};
std::string to_string(const Rect& r);  ///< "[x0,y0,x1,y1)"

/// How to cut an image into tiles: by count ("CxR": C columns, R rows, sizes differing by at
/// most one pixel) or by pixel size ("WxH": ragged last column and row).
/// A tile grid that does not fit its image (more columns or rows than pixels): a usage
/// error, refused before anything is allocated.
class TileGridError : public UsageError {
 public:
  using UsageError::UsageError;
};

struct TileSpec {
  enum class Kind { count, size };
  Kind kind = Kind::count;
  int a = 1, b = 1;  ///< columns x rows, or width x height in pixels
  static TileSpec by_count(int columns, int rows);
  static TileSpec by_size(int width, int height);
  /// Parse "AxB" (both >= 1); throws UsageError naming the text.
  static TileSpec parse(std::string_view text, Kind kind);
  /// The one text form of a tiling, what str() writes: "CxR" (a grid of C x R tiles), "WxHpx"
  /// (tiles of W x H pixels), or "tile:WxH" (the same, as sweep specs have written it). Used by
  /// the CLI's --tiles, sweep specs and Python alike; throws UsageError naming the
  /// text and the forms.
  static TileSpec from_text(std::string_view text);
  std::string str() const;  ///< "4x4" or "64x64px"; from_text reads it back
};

/// Tiles of a width x height image in row-major order, empty tiles dropped
/// (so more tiles than rows simply gives one row of tiles per pixel row).
std::vector<Rect> make_tiles(int width, int height, const TileSpec& spec);
/// make_tiles for a grid the user asked for: TileGridError when a grid by count has more
/// columns or rows than the image has pixels (make_tiles accepts such a grid, dropping the
/// empty tiles; the command line and the sweeps refuse it).
std::vector<Rect> make_fitting_tiles(int width, int height, const TileSpec& spec);

}  // namespace parz::sched
