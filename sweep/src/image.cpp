#include "parz/sweep/image.hpp"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "parz/sweep/error.hpp"

namespace parz::sweep {
namespace fs = std::filesystem;

Image::Image(int w, int h) : width(w), height(h) {
  if (w < 0 || h < 0) throw InputError("image: negative size " + std::to_string(w) + "x" + std::to_string(h));
  rgba.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 4, 0.0f);
}

unsigned char quantize8(float v) {
  if (!(v > 0.0f)) return 0;  // also maps NaN to 0
  if (v >= 1.0f) return 255;
  return static_cast<unsigned char>(std::lround(static_cast<double>(v) * 255.0));
}

std::vector<unsigned char> png_pixels(const Image& image, const ImageWriteOptions& options, int& channels) {
  channels = options.straight_alpha ? 4 : 3;
  const std::size_t n = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height);
  std::vector<unsigned char> q(n * static_cast<std::size_t>(channels));
  for (std::size_t p = 0; p < n; ++p) {
    const float* s = &image.rgba[p * 4];
    unsigned char* d = &q[p * static_cast<std::size_t>(channels)];
    const float a = s[3];
    if (options.straight_alpha) {
      for (int c = 0; c < 3; ++c) d[c] = a > 0.0f ? quantize8(s[c] / a) : 0;
      d[3] = quantize8(a);
    } else {
      const float t = a >= 1.0f ? 0.0f : (a > 0.0f ? 1.0f - a : 1.0f);  // NaN alpha: background only
      for (int c = 0; c < 3; ++c) d[c] = quantize8(s[c] + t * options.background[c]);
    }
  }
  return q;
}

std::string encode_image(const Image& image, const fs::path& path, const ImageWriteOptions& options) {
  const std::string ext = path.extension().string();
  const bool png = ext == ".png";
  if (!png && ext != ".exr")
    throw OutputError(path.string() + ": unsupported image extension '" + ext + "' (valid: .png, .exr)");
  if (image.width <= 0 || image.height <= 0)
    throw OutputError(path.string() + ": cannot write an empty " + std::to_string(image.width) + "x" +
                      std::to_string(image.height) + " image");
  // Encoded in memory (OIIO's IOVecOutput): the bytes then go through our checked writes,
  // because OpenImageIO's PNG writer does not report a short write.
  std::vector<unsigned char> bytes;
  OIIO::Filesystem::IOVecOutput proxy(bytes);
  auto out = OIIO::ImageOutput::create(ext.substr(1));  // by format name: "png", "exr"
  if (!out || !out->supports("ioproxy"))
    throw OutputError(path.string() + ": no in-memory image writer for '" + ext + "': " + OIIO::geterror());
  int channels = 4;
  std::vector<unsigned char> q;
  if (png) q = png_pixels(image, options, channels);
  OIIO::ImageSpec spec(image.width, image.height, channels, png ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT);
  if (channels == 4) spec.alpha_channel = 3;
  // The data we hand over is already what the file must hold (straight alpha in a PNG, the
  // premultiplied buffer in an EXR): "unassociated" stops OIIO from converting it.
  spec.attribute("oiio:UnassociatedAlpha", 1);
  if (!png) spec.attribute("compression", "zip");
  out->set_ioproxy(&proxy);
  if (!out->open(path.string(), spec)) {
    const std::string err = out->geterror();
    throw OutputError(path.string() + ": cannot encode: " + err);
  }
  bool ok = png ? out->write_image(OIIO::TypeDesc::UINT8, q.data()) : out->write_image(OIIO::TypeDesc::FLOAT, image.rgba.data());
  const std::string err = ok ? std::string() : out->geterror();
  ok = out->close() && ok;
  if (!ok) throw OutputError(path.string() + ": cannot encode: " + err);
  return std::string(bytes.begin(), bytes.end());
}

StagedFile stage_image(const Image& image, const fs::path& path, const ImageWriteOptions& options) {
  const std::string bytes = encode_image(image, path, options);
  StagedFile f(path);
  f.write(bytes);
  return f;
}

void write_image(const Image& image, const fs::path& path, const ImageWriteOptions& options) {
  stage_image(image, path, options).commit();
}

Image read_image(const fs::path& path) {
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // return stored values; no premultiplication on read
  auto in = OIIO::ImageInput::open(path.string(), &config);
  if (!in) throw InputError(path.string() + ": cannot read image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  const int nc = spec.nchannels;
  std::vector<float> buf(static_cast<std::size_t>(spec.width) * spec.height * nc);
  if (!in->read_image(0, 0, 0, nc, OIIO::TypeDesc::FLOAT, buf.data())) {
    const std::string err = in->geterror();
    throw InputError(path.string() + ": cannot decode image: " + err);
  }
  Image img(spec.width, spec.height);
  for (std::size_t p = 0; p < static_cast<std::size_t>(spec.width) * spec.height; ++p) {
    const float* s = &buf[p * nc];
    float* d = &img.rgba[p * 4];
    if (nc >= 3) { d[0] = s[0]; d[1] = s[1]; d[2] = s[2]; }
    else { d[0] = d[1] = d[2] = s[0]; }
    d[3] = nc == 4 ? s[3] : (nc == 2 ? s[1] : 1.0f);
  }
  return img;
}

ImageDiff compare(const Image& a, const Image& b) {
  ImageDiff d;
  d.same_size = a.width == b.width && a.height == b.height;
  if (!d.same_size) {
    d.max_abs = d.rmse = std::numeric_limits<double>::infinity();
    d.psnr = 0;
    d.differing_pixels = static_cast<std::size_t>(std::max(a.width * a.height, b.width * b.height));
    return d;
  }
  d.bitwise_equal = a.rgba.size() == 0 ||
                    std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size() * sizeof(float)) == 0;
  double se = 0;
  for (std::size_t p = 0; p < a.rgba.size() / 4; ++p) {
    bool differs = false;
    for (int c = 0; c < 4; ++c) {
      const float x = a.rgba[p * 4 + c], y = b.rgba[p * 4 + c];
      if (std::memcmp(&x, &y, sizeof x) != 0) differs = true;
      const double e = static_cast<double>(x) - static_cast<double>(y);
      d.max_abs = std::max(d.max_abs, std::abs(e));
      se += e * e;
    }
    d.differing_pixels += differs;
  }
  const double mse = a.rgba.empty() ? 0.0 : se / static_cast<double>(a.rgba.size());
  d.rmse = std::sqrt(mse);
  d.psnr = mse == 0 ? std::numeric_limits<double>::infinity() : 10 * std::log10(1.0 / mse);
  return d;
}

ImageDiff compare_colour(Image a, Image b) {
  for (auto* img : {&a, &b})
    for (std::size_t i = 3; i < img->rgba.size(); i += 4) img->rgba[i] = 0;
  return compare(a, b);
}

}  // namespace parz::sweep
