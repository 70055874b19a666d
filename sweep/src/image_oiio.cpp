// The OpenImageIO half of the image module, built as a plugin (the MODULE library
// parz_image_oiio) that image.cpp loads on the first image it encodes or reads. OpenImageIO
// brings about 260 shared libraries with it (its codecs, OpenCV, GDCM, ...); loaded at start-up
// they cost every process 0.4-0.5 s (an empty program linked with it: 0.38-0.51 s here), also
// the commands that never touch an image (policies, simulate, report, profile, ...).
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <exception>
#include <type_traits>

#include "image_plugin.hpp"

using parz::sweep::detail::DecodedImage;
using parz::sweep::detail::EncodeRequest;

extern "C" __attribute__((visibility("default"))) bool parz_image_encode(const EncodeRequest& rq,
                                                                         std::vector<unsigned char>& bytes,
                                                                         std::string& err) {
  try {
    // Encoded in memory (OIIO's IOVecOutput): the caller writes the bytes through its checked
    // writes, because OpenImageIO's PNG writer does not report a short write.
    OIIO::Filesystem::IOVecOutput proxy(bytes);
    auto out = OIIO::ImageOutput::create(rq.format);
    if (!out || !out->supports("ioproxy")) {
      err = std::string("no in-memory image writer for '.") + rq.format + "': " + OIIO::geterror();
      return false;
    }
    const OIIO::TypeDesc type = rq.uint8 ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT;
    OIIO::ImageSpec spec(rq.width, rq.height, rq.channels, type);
    if (rq.channels == 4) spec.alpha_channel = 3;
    // The data handed over is already what the file must hold (straight alpha in a PNG, the
    // premultiplied buffer in an EXR): "unassociated" stops OIIO from converting it.
    spec.attribute("oiio:UnassociatedAlpha", 1);
    if (rq.zip) spec.attribute("compression", "zip");
    out->set_ioproxy(&proxy);
    if (!out->open(rq.path, spec)) {
      err = "cannot encode: " + out->geterror();
      return false;
    }
    bool ok = out->write_image(type, rq.pixels);
    const std::string why = ok ? std::string() : out->geterror();
    ok = out->close() && ok;
    if (!ok) err = "cannot encode: " + why;
    return ok;
  } catch (const std::exception& e) {
    err = std::string("cannot encode: ") + e.what();
    return false;
  }
}

extern "C" __attribute__((visibility("default"))) bool parz_image_read(const char* path, DecodedImage& img,
                                                                       std::string& err) {
  try {
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);  // return stored values; no premultiplication on read
    auto in = OIIO::ImageInput::open(path, &config);
    if (!in) {
      err = "cannot read image: " + OIIO::geterror();
      return false;
    }
    const OIIO::ImageSpec& spec = in->spec();
    img.width = spec.width;
    img.height = spec.height;
    img.channels = spec.nchannels;
    img.pixels.assign(static_cast<std::size_t>(spec.width) * spec.height * spec.nchannels, 0.0f);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, img.pixels.data())) {
      err = "cannot decode image: " + in->geterror();
      return false;
    }
    return true;
  } catch (const std::exception& e) {
    err = std::string("cannot read image: ") + e.what();
    return false;
  }
}

// the loader casts what dlsym finds to these types: the definitions must match them
static_assert(std::is_same_v<decltype(&parz_image_encode), parz::sweep::detail::EncodeFn>);
static_assert(std::is_same_v<decltype(&parz_image_read), parz::sweep::detail::ReadFn>);
