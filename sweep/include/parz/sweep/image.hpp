// RGBA float image buffer (premultiplied alpha, row 0 at the top), PNG/EXR output through
// OpenImageIO and image comparison metrics. Writers go to a temporary name and rename, so a
// failed write leaves nothing behind. Image is a plain value; distinct pixels may be written
// concurrently by different threads.
#pragma once
#include <cstddef>
#include <filesystem>
#include <vector>

namespace parz::sweep {

struct Image {
  int width = 0;
  int height = 0;
  std::vector<float> rgba;  ///< width*height*4, row-major, row 0 at the top

  Image() = default;
  Image(int w, int h);
  float* pixel(int x, int y) { return rgba.data() + (static_cast<std::size_t>(y) * width + x) * 4; }
  const float* pixel(int x, int y) const {
    return rgba.data() + (static_cast<std::size_t>(y) * width + x) * 4;
  }
};

/// Write by extension: .png (8-bit, linear value * 255 rounded, clamped; no sRGB curve) or
/// .exr (32-bit float). Throws OutputError naming the path.
void write_image(const Image& image, const std::filesystem::path& path);
/// Read any format OpenImageIO reads, as float RGBA (missing channels: alpha 1, grey copied).
Image read_image(const std::filesystem::path& path);

/// 8-bit quantisation used by the PNG writer (exposed so tests can predict a round trip).
unsigned char quantize8(float v);

struct ImageDiff {
  bool same_size = false;
  bool bitwise_equal = false;       ///< memcmp of the float buffers
  std::size_t differing_pixels = 0; ///< pixels where any channel's bits differ
  double max_abs = 0.0;             ///< over all channels
  double rmse = 0.0;                ///< over all channels
  double psnr = 0.0;                ///< 10 log10(1 / mse), peak 1; +inf when mse = 0
};
ImageDiff compare(const Image& a, const Image& b);

}  // namespace parz::sweep
