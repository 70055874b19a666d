// The interface between image.cpp and its OpenImageIO plugin (image_oiio.cpp, built as the
// module parz_image_oiio and loaded with dlopen on the first image encoded or read). Not
// installed. Both sides are built by the same build, so the functions take C++ types; they
// have C linkage only so that dlsym finds them by name, and never throw: a failure returns
// false with the message in `err`.
#pragma once
#include <string>
#include <vector>

namespace parz::sweep::detail {

struct EncodeRequest {
  const char* format = "";       ///< OpenImageIO's format name: "png", "exr"
  const char* path = "";         ///< for OpenImageIO's messages only: the bytes go to `bytes`
  const void* pixels = nullptr;  ///< width * height * channels values, row 0 at the top
  bool uint8 = false;            ///< unsigned char values; else float
  int width = 0, height = 0, channels = 0;
  bool zip = false;  ///< EXR zip compression
};

struct DecodedImage {
  int width = 0, height = 0, channels = 0;
  std::vector<float> pixels;  ///< width * height * channels, as stored (no premultiplication)
};

using EncodeFn = bool (*)(const EncodeRequest& request, std::vector<unsigned char>& bytes, std::string& err);
using ReadFn = bool (*)(const char* path, DecodedImage& out, std::string& err);

inline constexpr const char* kEncodeSymbol = "parz_image_encode";
inline constexpr const char* kReadSymbol = "parz_image_read";

}  // namespace parz::sweep::detail
