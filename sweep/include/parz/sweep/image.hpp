// RGBA float image buffer (premultiplied alpha, row 0 at the top), PNG/EXR output through
// OpenImageIO (a plugin loaded on the first image: image.cpp) and image comparison metrics.
// Images are encoded in memory and written through a StagedFile (output.hpp): a failed write
// leaves nothing behind. Image is a plain value; distinct pixels may be written concurrently
// by different threads.
#pragma once
#include <cstddef>
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "parz/base/output.hpp"

namespace parz::sweep {

struct Image {
  int width = 0;
  int height = 0;
  std::vector<float> rgba;  ///< width*height*4, row-major, row 0 at the top

  Image() = default;
  Image(int w, int h);
  float* pixel(int x, int y) { return rgba.data() + (static_cast<std::size_t>(y) * width + x) * 4; }
  const float* pixel(int x, int y) const { return rgba.data() + (static_cast<std::size_t>(y) * width + x) * 4; }
};

/// How a PNG shows the premultiplied buffer. PNG stores straight (unassociated) alpha, so
/// writing the buffer verbatim would show every semi-transparent pixel too dark: by default
/// it is composited over `background` (the scene's image.background, black as in VTK and
/// ParaView) and stored as RGB; `straight_alpha` stores RGBA with the colour divided by alpha.
/// EXR always keeps the premultiplied float RGBA (its own convention).
struct ImageWriteOptions {
  std::array<float, 3> background{0.0f, 0.0f, 0.0f};
  bool straight_alpha = false;
};

/// The file's bytes by extension: .png (8-bit, linear value * 255 rounded, clamped; no sRGB
/// curve) or .exr (32-bit float, zip). Throws OutputError naming `path`.
std::string encode_image(const Image& image, const std::filesystem::path& path, const ImageWriteOptions& options = {});
/// Encode and write to a staged temporary; commit() (or commit_all) puts it in place.
StagedFile stage_image(const Image& image, const std::filesystem::path& path, const ImageWriteOptions& options = {});
/// Encode, write and commit.
void write_image(const Image& image, const std::filesystem::path& path, const ImageWriteOptions& options = {});
/// The 8-bit RGB (or straight RGBA) values a PNG stores for `image` under `options`.
std::vector<unsigned char> png_pixels(const Image& image, const ImageWriteOptions& options, int& channels);
/// Read any format OpenImageIO reads, as float RGBA (missing channels: alpha 1, grey copied).
Image read_image(const std::filesystem::path& path);

/// Load the image plugin now (it loads itself on the first image anyway): a program that will
/// write images calls this before its long work, so that a broken installation fails first.
/// Throws std::runtime_error naming the paths it tried.
void require_image_io();

/// 8-bit quantisation used by the PNG writer (exposed so tests can predict a round trip).
unsigned char quantize8(float v);

struct ImageDiff {
  bool same_size = false;
  bool bitwise_equal = false;        ///< memcmp of the float buffers
  std::size_t differing_pixels = 0;  ///< pixels where any channel's bits differ
  double max_abs = 0.0;              ///< over all channels
  double rmse = 0.0;                 ///< over all channels
  double psnr = 0.0;                 ///< 10 log10(1 / mse), peak 1; +inf when mse = 0
};
ImageDiff compare(const Image& a, const Image& b);
/// compare() over the colour channels only (alpha set aside): the error against an image
/// without alpha, such as another renderer's PNG over black, or a converged reference.
ImageDiff compare_colour(Image a, Image b);

}  // namespace parz::sweep
