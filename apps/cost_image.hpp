// Per-pixel cost images on disk, the two ends of `render --cost-image` and `simulate
// --cost-image`: seconds per pixel, row-major, row 0 at the top. Two formats, by extension:
// .npy (NumPy's array file: float64 or float32, 2-D, what numpy.save writes and numpy.load
// reads, exact) and any image OpenImageIO reads (.exr: 32-bit float, its first channel).
//
// The .npy reader is our own (about 100 lines): no Debian package offers a C++ one, the format
// is a fixed magic, a length and a Python dict literal of three keys (descr, fortran_order,
// shape), and a strict reader can name each fault and bound every size before it reads.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include "parz/base/output.hpp"

namespace parz::app {

struct CostImage {
  int width = 0, height = 0;
  std::vector<double> seconds;  ///< width * height
};

/// Read a .npy array of shape (height, width), dtype <f8, >f8, <f4 or >f4, C or Fortran order;
/// InputError "PATH: ..." naming the fault (magic, version, header key, dtype, shape, size).
CostImage read_npy(const std::filesystem::path& path);
/// The bytes of a .npy file (version 1.0, <f8, C order) holding `c`.
std::string npy_bytes(const CostImage& c);

/// Read a cost image by extension: .npy, or an image (first channel). InputError naming PATH.
CostImage read_cost_image(const std::filesystem::path& path);
/// A staged file holding `c` in the format of `path`'s extension (.npy or .exr); commit it.
StagedFile stage_cost_image(const CostImage& c, const std::filesystem::path& path);

}  // namespace parz::app
