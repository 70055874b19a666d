// Images: the buffer, PNG/EXR encoding and reading through OpenImageIO, and comparison.
// OpenImageIO lives in a plugin (image_oiio.cpp, the module parz_image_oiio) loaded on the
// first image encoded or read, so that a process that never touches an image does not load
// its ~260 shared libraries (0.4-0.5 s of every start-up here).
#include "parz/sweep/image.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "image_plugin.hpp"
#include "parz/base/error.hpp"

namespace parz::sweep {
namespace fs = std::filesystem;

namespace {

struct ImagePlugin {
  detail::EncodeFn encode = nullptr;
  detail::ReadFn read = nullptr;
};

/// Where the plugin may be, in order: $PARZ_IMAGE_PLUGIN alone when set; beside the binary
/// holding this code as an installed tree lays it out (BIN/../LIBDIR/parzsweep/, and from the
/// Python module's directory), so that an installed or moved tree finds its own; the build
/// tree's; the configured install path.
std::vector<std::string> plugin_candidates() {
  if (const char* env = std::getenv("PARZ_IMAGE_PLUGIN"); env && *env) return {env};
  std::vector<std::string> out;
  auto add = [&out](const std::string& path) {  // once each: the program is often found twice
    if (std::find(out.begin(), out.end(), path) == out.end()) out.push_back(path);
  };
  auto beside = [&add](const fs::path& binary) {
    std::error_code ec;
    const fs::path d = fs::canonical(binary, ec).parent_path();
    if (ec) return;
    add((d / ".." / PARZ_IMAGE_PLUGIN_LIBDIR / "parzsweep" / PARZ_IMAGE_PLUGIN_NAME)
            .lexically_normal()
            .string());  // BIN/parzsweep
    // the Python module, installed as LIBDIR/python3/dist-packages/parzsweep/_parzsweep*.so
    add((d / ".." / ".." / ".." / "parzsweep" / PARZ_IMAGE_PLUGIN_NAME).lexically_normal().string());
  };
  // the object holding this code: the program (dladdr names it by its argv[0], which may be a
  // bare name found on PATH, so /proc/self/exe too) or the Python module
  Dl_info info{};
  static const int anchor = 0;
  beside("/proc/self/exe");
  if (dladdr(&anchor, &info) && info.dli_fname && *info.dli_fname) beside(info.dli_fname);
  add(PARZ_IMAGE_PLUGIN_BUILD);
  add(PARZ_IMAGE_PLUGIN_INSTALL);
  return out;
}

ImagePlugin load_plugin() {
  std::string tried;
  auto failed = [&tried](const std::string& path, const std::string& why) {
    tried += (tried.empty() ? "" : "; ") + path + " (" + why + ")";
  };
  for (const std::string& path : plugin_candidates()) {
    std::error_code ec;
    if (!fs::exists(path, ec)) {
      failed(path, "not found");
      continue;
    }
    void* h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) {
      const char* why = dlerror();
      failed(path, why ? why : "dlopen failed");
      continue;
    }
    ImagePlugin p;
    p.encode = reinterpret_cast<detail::EncodeFn>(dlsym(h, detail::kEncodeSymbol));
    p.read = reinterpret_cast<detail::ReadFn>(dlsym(h, detail::kReadSymbol));
    if (p.encode && p.read) return p;  // kept loaded for the process's life
    failed(path, "not parzsweep's image plugin");
    dlclose(h);
  }
  throw std::runtime_error("images: cannot load the OpenImageIO plugin " PARZ_IMAGE_PLUGIN_NAME "; tried " + tried +
                           " (PARZ_IMAGE_PLUGIN=PATH names it)");
}

/// The plugin, loaded once per process (thread-safe; a failed load is retried next time).
const ImagePlugin& plugin() {
  static const ImagePlugin p = load_plugin();
  return p;
}

}  // namespace

void require_image_io() { plugin(); }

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
  int channels = 4;
  std::vector<unsigned char> q;
  if (png) q = png_pixels(image, options, channels);
  detail::EncodeRequest rq;
  const std::string format = ext.substr(1), where = path.string();  // by format name: "png", "exr"
  rq.format = format.c_str();
  rq.path = where.c_str();
  rq.pixels = png ? static_cast<const void*>(q.data()) : static_cast<const void*>(image.rgba.data());
  rq.uint8 = png;
  rq.width = image.width;
  rq.height = image.height;
  rq.channels = channels;
  rq.zip = !png;
  std::vector<unsigned char> bytes;
  std::string err;
  if (!plugin().encode(rq, bytes, err)) throw OutputError(where + ": " + err);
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
  // A path that is no regular file is refused here, not by OpenImageIO: for a file that is not
  // there it tries its format plugins one by one (dlopen, dlclose), and under LeakSanitizer a
  // closed plugin's thread-local block left a stale entry that crashed the leak check at exit
  // (exit 134 for `render --reference none.exr`, 2026-12-25).
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (!fs::exists(st)) throw InputError(path.string() + ": cannot read image: no such file");
  if (!fs::is_regular_file(st)) throw InputError(path.string() + ": cannot read image: not a regular file");
  detail::DecodedImage buf;
  std::string err;
  if (!plugin().read(path.string().c_str(), buf, err)) throw InputError(path.string() + ": " + err);
  const int nc = buf.channels;
  Image img(buf.width, buf.height);
  for (std::size_t p = 0; p < static_cast<std::size_t>(buf.width) * buf.height; ++p) {
    const float* s = &buf.pixels[p * nc];
    float* d = &img.rgba[p * 4];
    if (nc >= 3) {
      d[0] = s[0];
      d[1] = s[1];
      d[2] = s[2];
    } else {
      d[0] = d[1] = d[2] = s[0];
    }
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
  d.bitwise_equal = a.rgba.size() == 0 || std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size() * sizeof(float)) == 0;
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
