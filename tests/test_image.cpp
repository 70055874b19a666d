#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>

#include "parz/base/error.hpp"
#include "parz/sweep/image.hpp"
#include "support/support.hpp"

using namespace parz::sweep;
using Catch::Matchers::Contains;

namespace {
Image gradient(int w, int h) {
  Image img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      float* p = img.pixel(x, y);
      p[0] = static_cast<float>(x) / static_cast<float>(w);
      p[1] = static_cast<float>(y) / static_cast<float>(h);
      p[2] = 0.123456789f;
      p[3] = 0.5f + 0.25f * static_cast<float>((x + y) % 2);
    }
  return img;
}
}  // namespace

TEST_CASE("EXR round trip is exact, PNG round trip is the 8-bit quantisation", "[unit][image]") {
  parz::test::ScratchDir dir("img");
  const Image img = gradient(37, 21);
  write_image(img, dir / "a.exr");
  const Image e = read_image(dir / "a.exr");
  CHECK(compare(img, e).bitwise_equal);

  // PNG: RGB composited over the background (black by default: the premultiplied colour)
  write_image(img, dir / "a.png");
  const Image p = read_image(dir / "a.png");
  REQUIRE(p.width == 37);
  REQUIRE(p.height == 21);
  for (std::size_t i = 0; i < img.rgba.size(); ++i)
    REQUIRE(std::lround(p.rgba[i] * 255.0f) == (i % 4 == 3 ? 255 : quantize8(img.rgba[i])));
  // only the final files remain: the temporary names were renamed away
  std::size_t files = 0;
  for ([[maybe_unused]] auto& f : std::filesystem::directory_iterator(dir.path())) ++files;
  CHECK(files == 2);
}

TEST_CASE("quantize8 rounds linear values and clamps", "[unit][image]") {
  CHECK(quantize8(0.0f) == 0);
  CHECK(quantize8(-1.0f) == 0);
  CHECK(quantize8(std::nanf("")) == 0);
  CHECK(quantize8(1.0f) == 255);
  CHECK(quantize8(2.0f) == 255);
  CHECK(quantize8(0.5f) == 128);  // 127.5 rounds away from zero
  CHECK(quantize8(0.4f / 255.0f) == 0);
}

TEST_CASE("image comparison metrics on hand-made images", "[unit][image]") {
  Image a(2, 2), b(2, 2);
  CHECK(compare(a, b).bitwise_equal);
  CHECK(std::isinf(compare(a, b).psnr));
  b.pixel(1, 0)[0] = 0.5f;
  b.pixel(0, 1)[3] = -0.25f;
  const ImageDiff d = compare(a, b);
  CHECK_FALSE(d.bitwise_equal);
  CHECK(d.differing_pixels == 2);
  CHECK(d.max_abs == 0.5);
  // mse over 16 channel values = (0.25 + 0.0625) / 16
  const double mse = (0.25 + 0.0625) / 16;
  CHECK(d.rmse == Approx(std::sqrt(mse)));
  CHECK(d.psnr == Approx(10 * std::log10(1 / mse)));
  // -0.0 and +0.0 are equal numbers but different bits
  Image z(1, 1);
  z.pixel(0, 0)[0] = -0.0f;
  const ImageDiff dz = compare(Image(1, 1), z);
  CHECK(dz.differing_pixels == 1);
  CHECK(dz.max_abs == 0.0);
  CHECK_FALSE(compare(Image(1, 2), Image(2, 1)).same_size);
  // colour only: the alpha difference of b's pixel (0, 1) is set aside
  const ImageDiff dc = compare_colour(a, b);
  CHECK(dc.differing_pixels == 1);
  CHECK(dc.rmse == Approx(std::sqrt(0.25 / 16)));
}

TEST_CASE("image writers fail cleanly and leave nothing behind", "[unit][image][errors]") {
  parz::test::ScratchDir dir("imgbad");
  const Image img = gradient(4, 4);
  CHECK_THROWS_WITH(write_image(img, dir / "x.bmp"), Contains("unsupported image extension '.bmp'"));
  CHECK_THROWS_AS(write_image(img, dir / "missing_dir" / "x.png"), parz::OutputError);
  CHECK_THROWS_AS(write_image(Image(0, 0), dir / "e.png"), parz::OutputError);
  CHECK(std::filesystem::is_empty(dir.path()));
  CHECK_THROWS_WITH(read_image(dir / "nope.png"), Contains("nope.png"));
}

TEST_CASE("PNG holds what viewers expect: RGB over image.background, or straight alpha", "[unit][image]") {
  parz::test::ScratchDir dir("png");
  Image img(3, 1);
  const float px[3][4] = {{0.25f, 0.1f, 0.0f, 0.5f}, {0.0f, 0.0f, 0.0f, 0.0f}, {0.3f, 0.6f, 0.9f, 1.0f}};
  for (int x = 0; x < 3; ++x)
    for (int c = 0; c < 4; ++c) img.pixel(x, 0)[c] = px[x][c];

  ImageWriteOptions white;
  white.background = {1.0f, 1.0f, 1.0f};
  write_image(img, dir / "white.png", white);
  const Image w = read_image(dir / "white.png");
  auto byte = [](float v) { return std::lround(v * 255.0f); };
  CHECK(byte(w.pixel(0, 0)[0]) == quantize8(0.25f + 0.5f));  // c + (1 - a) * background
  CHECK(byte(w.pixel(0, 0)[1]) == quantize8(0.1f + 0.5f));
  CHECK(byte(w.pixel(0, 0)[2]) == quantize8(0.5f));
  CHECK(byte(w.pixel(1, 0)[0]) == 255);              // empty: the background
  CHECK(byte(w.pixel(2, 0)[2]) == quantize8(0.9f));  // opaque: the colour itself
  CHECK(byte(w.pixel(0, 0)[3]) == 255);              // no alpha channel: opaque

  ImageWriteOptions straight;
  straight.straight_alpha = true;
  write_image(img, dir / "straight.png", straight);
  const Image s = read_image(dir / "straight.png");
  CHECK(byte(s.pixel(0, 0)[0]) == quantize8(0.25f / 0.5f));  // colour divided by alpha
  CHECK(byte(s.pixel(0, 0)[3]) == quantize8(0.5f));
  CHECK(byte(s.pixel(1, 0)[0]) == 0);
  CHECK(byte(s.pixel(1, 0)[3]) == 0);
  CHECK(byte(s.pixel(2, 0)[1]) == quantize8(0.6f));
}
