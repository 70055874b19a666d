// The kernel's invariants: the image is memcmp-equal whatever tiling, band size, empty-space
// skipping setting, and whether the sweep or the independent DDA oracle computes it; also
// with every scheduling policy at every thread count. Plus extreme scenes and bounded memory.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string_view>
#include <tuple>

#include "parz/adapter/kernel_tile_renderer.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"
#include "support/kernel_setup.hpp"
#include "support/support.hpp"

using namespace parz;
using nlohmann::json;
using sweep::Image;
using sweep::PixelRect;

namespace {

std::vector<PixelRect> to_pixel(const std::vector<sched::Rect>& t) {
  std::vector<PixelRect> out;
  for (const auto& r : t) out.push_back({r.x0, r.y0, r.x1, r.y1});
  return out;
}
std::vector<PixelRect> grid(int w, int h, int c, int r) {
  return to_pixel(sched::make_tiles(w, h, sched::TileSpec::by_count(c, r)));
}
std::vector<PixelRect> pixels(int w, int h, int tw, int th) {
  return to_pixel(sched::make_tiles(w, h, sched::TileSpec::by_size(tw, th)));
}
std::vector<PixelRect> bands(int w, int h, int rows) { return pixels(w, h, w, rows); }

/// Render each task as Frame::render_bands with band heights cycling through `heights`; a
/// task stops after `stop_after` bands (0: never) and its remaining rows go to a second
/// render_bands call, as rows a banded policy gives away. Counters summed into `total`.
Image render_banded(const test::KernelSetup& k, const std::vector<PixelRect>& tasks, const std::vector<int>& heights,
                    int stop_after = 0, sweep::SweepCounters* total = nullptr) {
  Image img = k.blank();
  for (const auto& task : tasks) {
    int y = task.y0;
    while (y < task.y1) {
      std::size_t i = 0;
      int given = 0;
      const PixelRect rest{task.x0, y, task.x1, task.y1};
      const auto c = k.frame->render_bands(rest, img, [&]() -> std::optional<PixelRect> {
        if (y >= task.y1 || (stop_after && given == stop_after)) return std::nullopt;
        const int y1 = std::min(task.y1, y + heights[i++ % heights.size()]);
        ++given;
        const PixelRect b{task.x0, y, task.x1, y1};
        y = y1;
        return b;
      });
      if (total) *total += c;
    }
  }
  return img;
}

bool same(const Image& a, const Image& b) {
  return a.width == b.width && a.height == b.height &&
         std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size() * sizeof(float)) == 0;
}
double coverage(const Image& a) {  // fraction of pixels with any opacity: the test must see something
  std::size_t n = 0;
  for (std::size_t i = 3; i < a.rgba.size(); i += 4) n += a.rgba[i] > 0;
  return static_cast<double>(n) / static_cast<double>(a.rgba.size() / 4);
}

struct View {
  const char* name;
  std::vector<std::string> set;
};
std::vector<View> views() {
  return {{"axis-aligned", {"camera.azimuth=0", "camera.elevation=0"}},
          {"45 degrees (depth ties)", {"camera.azimuth=45", "camera.elevation=0"}},
          {"oblique", {"camera.azimuth=30", "camera.elevation=20", "camera.roll=10"}},
          {"perspective oblique", {"camera.projection=perspective", "camera.azimuth=-35", "camera.elevation=25"}},
          {"perspective axis-aligned", {"camera.projection=perspective", "camera.azimuth=0", "camera.elevation=0"}}};
}

void check_invariance(const json& scene, const std::string& what, bool one_pixel_tiles) {
  for (const auto& view : views()) {
    INFO("reproduce: scene " << what << ", view " << view.name);
    auto k = test::make_kernel(scene, view.set);
    const int w = k->width(), h = k->height();
    const Image whole = k->render_whole();
    CHECK(coverage(whole) > 0.01);
    CHECK(same(whole, k->render(grid(w, h, 2, 2))));
    CHECK(same(whole, k->render(grid(w, h, 7, 13))));
    CHECK(same(whole, k->render(pixels(w, h, 16, 16))));
    if (one_pixel_tiles) CHECK(same(whole, k->render(pixels(w, h, 1, 1))));
    for (int rows : {1, 3, 8}) CHECK(same(whole, k->render(bands(w, h, rows))));
    // bands sharing their task's shaft: uneven heights, tasks stopped and resumed, and a task
    // of several 64-pixel blocks (the whole image)
    CHECK(same(whole, render_banded(*k, grid(w, h, 2, 2), {1, 3, 2, 8})));
    CHECK(same(whole, render_banded(*k, grid(w, h, 3, 2), {4}, 2)));
    CHECK(same(whole, render_banded(*k, {{0, 0, w, h}}, {5, 1, 70})));
    auto off = test::make_kernel(scene, [&] {
      auto s = view.set;
      s.push_back("render.skip_empty=false");
      return s;
    }());
    CHECK(same(whole, off->render_whole()));
    Image oracle = k->blank();
    k->frame->render_oracle({0, 0, w, h}, oracle);
    CHECK(same(whole, oracle));
    // the ray traversal: skipping on and off, whole and in tiles
    for (const char* skip : {"render.skip_empty=true", "render.skip_empty=false"}) {
      auto rays = test::make_kernel(scene, [&] {
        auto s = view.set;
        s.push_back("render.traversal=\"rays\"");
        s.push_back(skip);
        return s;
      }());
      INFO("rays, " << skip);
      // whole with skipping, in tiles without: each pixel's walk is the same either way
      const bool skipping = std::string_view(skip).ends_with("true");
      CHECK(same(whole, skipping ? rays->render_whole() : rays->render(grid(w, h, 7, 13))));
    }
  }
}

json generated(const json& volume, const json& tf, int w, int h) {
  return {{"volume", volume},
          {"transfer_function", tf},
          {"image", {{"width", w}, {"height", h}}},
          {"render", {{"early_termination", 1e-3}}}};
}

}  // namespace

TEST_CASE("tilings, bands, skipping and the oracle give the same bits: generated volumes", "[invariant][kernel]") {
  check_invariance(generated({{"generator", "marschner-lobb"}, {"size", {17, 17, 17}}},
                             {{"preset", "threshold"}, {"threshold", 0.3}, {"max_opacity", 0.6}}, 31, 23),
                   "marschner-lobb 17^3, 31x23", true);
  check_invariance(generated({{"generator", "blobs"}, {"size", {20, 16, 12}}, {"spacing", {1, 1.5, 2}}},
                             {{"color", {{0, 1, 0.2, 0}, {0.5, 0, 1, 0.3}, {1, 1, 1, 1}}},
                              {"opacity", {{0, 0}, {0.2, 0}, {0.5, 0.8}, {0.8, 0.1}, {1.2, 0.9}}}},
                             61, 47),
                   "blobs 20x16x12 spacing 1,1.5,2, 61x47", false);
}

namespace {
/// Three small blobs far apart in 64^3 samples: long empty stretches between them, where the
/// ray traversal jumps by the classification's empty_distance().
json sparse_blobs(int w, int h) {
  json blobs = json::array({{{"centre", {0.2, 0.25, 0.3}}, {"sigma", 0.07}, {"amplitude", 1.0}},
                            {{"centre", {0.8, 0.7, 0.75}}, {"sigma", 0.06}, {"amplitude", 1.0}},
                            {{"centre", {0.3, 0.8, 0.6}}, {"sigma", 0.05}, {"amplitude", 1.0}}});
  return generated({{"generator", "blobs"}, {"size", {64, 61, 59}}, {"spacing", {1, 1.25, 0.75}}, {"blobs", blobs}},
                   {{"preset", "threshold"}, {"threshold", 0.3}, {"max_opacity", 0.6}}, w, h);
}
}  // namespace

TEST_CASE("empty_distance is the chessboard distance over 2x2x2-cell blocks", "[unit][kernel]") {
  auto k = test::make_kernel(sparse_blobs(8, 8));
  const sweep::Classification& cls = *k->cls;
  const auto nc = cls.cells();
  const std::int64_t bx = (nc[0] + 1) / 2, by = (nc[1] + 1) / 2, bz = (nc[2] + 1) / 2;
  std::vector<std::array<std::int64_t, 3>> occupied;
  for (std::int64_t z = 0; z < bz; ++z)
    for (std::int64_t y = 0; y < by; ++y)
      for (std::int64_t x = 0; x < bx; ++x) {
        bool any = false;
        for (int q = 0; q < 8; ++q) {
          const std::int64_t i = 2 * x + (q & 1), j = 2 * y + (q >> 1 & 1), c = 2 * z + (q >> 2);
          any = any || (i < nc[0] && j < nc[1] && c < nc[2] && cls.active(i, j, c));
        }
        if (any) occupied.push_back({x, y, z});
      }
  REQUIRE(!occupied.empty());
  const auto& d = cls.empty_distance();
  REQUIRE(d.size() == static_cast<std::size_t>(bx * by * bz));
  int worst = 0, far = 0;
  for (std::int64_t z = 0; z < bz; ++z)
    for (std::int64_t y = 0; y < by; ++y)
      for (std::int64_t x = 0; x < bx; ++x) {
        std::int64_t best = 255;
        for (const auto& o : occupied)
          best = std::min(best, std::max({std::abs(o[0] - x), std::abs(o[1] - y), std::abs(o[2] - z)}));
        const int got = d[static_cast<std::size_t>(x + bx * (y + by * z))];
        if (got != best) ++worst;
        far = std::max(far, got);
      }
  CHECK(worst == 0);
  CHECK(far >= 8);  // long jumps are exercised by the next test
}

TEST_CASE("the ray traversal's jumps over empty space keep the sweep's bits", "[invariant][kernel]") {
  for (const auto& view : views()) {
    INFO("reproduce: three small blobs in 64x61x59 samples, view " << view.name);
    auto sweep_k = test::make_kernel(sparse_blobs(67, 53), view.set);
    auto rays_k = test::make_kernel(sparse_blobs(67, 53), [&] {
      auto s = view.set;
      s.push_back("render.traversal=\"rays\"");
      return s;
    }());
    const Image whole = sweep_k->render(grid(67, 53, 3, 2));
    CHECK(coverage(whole) > 0.01);
    CHECK(same(whole, rays_k->render_whole()));
    CHECK(same(whole, rays_k->render(pixels(67, 53, 16, 16))));
  }
}

TEST_CASE("an odd 301x157 image in 7x13 tiles and 64x64-pixel tiles", "[invariant][kernel]") {
  for (const auto& view : views()) {
    INFO("reproduce: marschner-lobb 17^3, 301x157, view " << view.name);
    auto k = test::make_kernel(generated({{"generator", "marschner-lobb"}, {"size", {17, 17, 17}}},
                                         {{"preset", "threshold"}, {"threshold", 0.3}, {"max_opacity", 0.6}}, 301, 157),
                               view.set);
    const Image whole = k->render_whole();
    CHECK(coverage(whole) > 0.01);
    CHECK(same(whole, k->render(grid(301, 157, 7, 13))));
    CHECK(same(whole, k->render(pixels(301, 157, 64, 64))));
    CHECK(same(whole, k->render(bands(301, 157, 8))));
    // one task of 5x3 blocks in bands that cross block rows; points count once per block
    sweep::SweepCounters banded, tiles, per_band;
    CHECK(same(whole, render_banded(*k, {{0, 0, 301, 157}}, {7, 60, 1}, 0, &banded)));
    Image scratch = k->blank();
    tiles = k->frame->render({0, 0, 301, 157}, scratch);
    for (const auto& b : bands(301, 157, 8)) per_band += k->frame->render(b, scratch);
    CHECK(banded.points == tiles.points);
    CHECK(banded.fragments == tiles.fragments);
    CHECK(banded.segments == tiles.segments);
    CHECK(per_band.points > tiles.points);  // what sharing the shaft saves
  }
}

TEST_CASE("render_bands refuses bands that are not rows of its task going down", "[unit][kernel][errors]") {
  auto k = test::make_kernel(generated({{"generator", "marschner-lobb"}, {"size", {9, 9, 9}}},
                                       {{"preset", "threshold"}, {"threshold", 0.3}}, 20, 20));
  Image img = k->blank();
  auto feed = [](std::vector<PixelRect> v) {
    return [v, i = std::size_t{0}]() mutable -> std::optional<PixelRect> {
      if (i == v.size()) return std::nullopt;
      return v[i++];
    };
  };
  const PixelRect task{0, 0, 20, 20};
  CHECK_THROWS_WITH(k->frame->render_bands(task, img, feed({{0, 0, 10, 4}})), Catch::Contains("full-width rows"));
  CHECK_THROWS_WITH(k->frame->render_bands(task, img, feed({{0, 4, 20, 8}, {0, 0, 20, 4}})),
                    Catch::Contains("below the last band"));
  CHECK_THROWS_WITH(k->frame->render_bands(task, img, feed({{0, 10, 20, 24}})), Catch::Contains("rows 10..24"));
  CHECK_NOTHROW(k->frame->render_bands(task, img, feed({})));
}

TEST_CASE("pixel centres exactly on grid planes", "[invariant][kernel]") {
  // 9^3 vertices (extent 8, centre 4); odd image with parallel scale = height/2 puts pixel
  // centres on integer world coordinates: rays run exactly along grid planes.
  const double radius = 0.5 * std::sqrt(3.0 * 64.0);
  json scene = generated({{"generator", "shell"}, {"size", {9, 9, 9}}, {"radius", 0.6}, {"thickness", 0.4}},
                         {{"preset", "threshold"}, {"threshold", 0.1}, {"max_opacity", 0.7}}, 15, 15);
  scene["camera"] = {{"zoom", radius / 7.5}};
  auto k = test::make_kernel(scene);
  const Image whole = k->render_whole();
  CHECK(coverage(whole) > 0.1);
  CHECK(same(whole, k->render(pixels(15, 15, 1, 1))));
  CHECK(same(whole, k->render(bands(15, 15, 2))));
  Image oracle = k->blank();
  k->frame->render_oracle({0, 0, 15, 15}, oracle);
  CHECK(same(whole, oracle));
  auto off = test::make_kernel(scene, {"render.skip_empty=false"});
  CHECK(same(whole, off->render_whole()));
  // The ray traversal on the same edges, from four sides (each flips a forward direction):
  // there its cheap crossing estimate must hand every crossing on a cell edge to hit()'s
  // arithmetic and half-open rules.
  for (const double azimuth : {0.0, 90.0, 180.0, 270.0}) {
    INFO("azimuth " << azimuth);
    json turned = scene;
    turned["camera"]["azimuth"] = azimuth;
    auto swept = test::make_kernel(turned);
    const Image ref = swept->render_whole();
    CHECK(coverage(ref) > 0.1);
    for (const char* skip : {"render.skip_empty=true", "render.skip_empty=false"}) {
      INFO(skip);
      auto rays = test::make_kernel(turned, {"render.traversal=\"rays\"", skip});
      CHECK(same(ref, rays->render_whole()));
      CHECK(same(ref, rays->render(pixels(15, 15, 4, 4))));
    }
  }
}

TEST_CASE("views a hair off an axis: the sweep's crossing estimate keeps every crossing", "[invariant][kernel]") {
  // Orthographic rays nearly parallel to a grid axis's planes cross them far along the ray,
  // where hit()'s rounding grows with the distance: the face loop's estimate (cross_est) must
  // widen its tolerance with it, or reject a pixel hit() takes. The sanitizer builds also
  // check every rejection against hit() (sweep.cpp).
  const json scene = generated({{"generator", "marschner-lobb"}, {"size", {17, 17, 17}}},
                               {{"preset", "threshold"}, {"threshold", 0.3}, {"max_opacity", 0.6}}, 41, 37);
  for (const auto& [azimuth, elevation] :
       {std::pair{"1e-9", "0"}, std::pair{"1e-5", "1e-7"}, std::pair{"89.99999", "1e-6"}, std::pair{"45", "89.9999"}}) {
    INFO("reproduce: marschner-lobb 17^3, 41x37, azimuth " << azimuth << ", elevation " << elevation);
    auto k = test::make_kernel(
        scene, {std::string("camera.azimuth=") + azimuth, std::string("camera.elevation=") + elevation});
    const Image whole = k->render_whole();
    CHECK(coverage(whole) > 0.01);
    Image oracle = k->blank();
    k->frame->render_oracle({0, 0, 41, 37}, oracle);
    CHECK(same(whole, oracle));
    CHECK(same(whole, k->render(pixels(41, 37, 8, 8))));
  }
}

TEST_CASE("tilings, bands, skipping and the oracle give the same bits: fuel and lobster", "[invariant][kernel][data]") {
  const auto dir = test::data_dir();
  if (!dir) {
    test::skip(std::string("no dataset directory at ") + PARZ_DEFAULT_DATA_DIR + " (set PARZ_DATA_DIR)");
    return;
  }
  for (const auto& [file, threshold] :
       {std::pair{"fuel_64x64x64_uint8.nhdr", 75}, std::pair{"lobster_301x324x56_uint8.nhdr", 27}}) {
    json scene = {{"volume", {{"path", (*dir / file).string()}}},
                  {"transfer_function", {{"preset", "threshold"}, {"threshold", threshold}, {"max_opacity", 0.5}}},
                  {"image", {{"width", 72}, {"height", 61}}}};
    check_invariance(scene, std::string(file) + ", threshold " + std::to_string(threshold) + ", 72x61", false);
  }
}

TEST_CASE("the ray traversal is the full-size oracle: the four shared scenes", "[invariant][kernel][data]") {
  const auto dir = test::data_dir();
  const auto scenes = dir ? dir->parent_path() / "scenes" : std::filesystem::path();
  if (!dir || !std::filesystem::is_directory(scenes)) {
    test::skip("no scene directory beside the dataset directory " + std::string(PARZ_DEFAULT_DATA_DIR) +
               " (set PARZ_DATA_DIR)");
    return;
  }
  // Full size (512x512) in three views; the sanitizer builds, 10-20 times slower, check a
  // 128x128 frame in the scene's own view
  const std::vector<std::string> size =
      PARZ_SANITIZED ? std::vector<std::string>{"image.width=128", "image.height=128"} : std::vector<std::string>{};
  for (const char* name : {"fuel", "lobster", "mri_head", "cthead"}) {
    const auto path = scenes / (std::string(name) + ".json");
    if (!std::filesystem::exists(path)) {
      test::skip(path.string() + " not found");
      continue;
    }
    const json scene = sweep::read_scene_json(path.string());
    std::vector<std::vector<std::string>> views = {{}};
    if (!PARZ_SANITIZED)
      views.insert(views.end(), {{"camera.azimuth=-50", "camera.elevation=35"}, {"camera.projection=\"perspective\""}});
    for (const auto& view : views) {
      auto set = size;
      set.insert(set.end(), view.begin(), view.end());
      auto sweep_k = test::make_kernel(scene, set, scenes.string());
      set.push_back("render.traversal=\"rays\"");
      auto rays_k = test::make_kernel(scene, set, scenes.string());
      INFO("reproduce: " << path.string() << " " << (view.empty() ? "as given" : view[0])
                         << ", sweep in 8x8 tiles against rays");
      const Image swept = sweep_k->render(grid(sweep_k->width(), sweep_k->height(), 8, 8));
      CHECK(coverage(swept) > 0.01);
      CHECK(same(swept, rays_k->render_whole()));
    }
  }
}

TEST_CASE("every policy at every thread count gives the serial image", "[invariant][kernel][scheduling]") {
  // fuel when present, else the built-in blob scene: both have uneven load
  const auto dir = test::data_dir();
  json scene = sweep::default_scene_json();
  if (dir)
    scene = {{"volume", {{"path", (*dir / "fuel_64x64x64_uint8.nhdr").string()}}},
             {"transfer_function", {{"preset", "threshold"}, {"threshold", 75}, {"max_opacity", 0.5}}}};
  else
    std::printf("NOTE: fuel not found under %s; the policy x thread invariant uses the built-in scene\n",
                PARZ_DEFAULT_DATA_DIR);
  scene["image"] = {{"width", 97}, {"height", 83}};
  auto k = test::make_kernel(scene);
  const Image serial = k->render_whole();
  CHECK(coverage(serial) > 0.01);
  const auto tiles = sched::make_tiles(97, 83, sched::TileSpec::by_count(5, 7));
  const std::vector<std::string> specs = policies::builtin_registry().contract_specs();
  for (int n : {1, 2, 3, 4, 8, 16}) {
    sched::Executor ex(n);
    for (const auto& spec : specs) {
      INFO("reproduce: policy " << spec << ", threads " << n << ", tiles 5x7, image 97x83");
      Image img = k->blank();
      adapter::KernelTileRenderer r(*k->frame, img);
      auto policy = policies::builtin_registry().create(spec);
      ex.run(*policy, r, tiles);
      CHECK(same(serial, img));
    }
  }
}

TEST_CASE("extreme scenes render finite images", "[stability][kernel]") {
  // every case under both traversals, and with the trilinear field sampled inside segments
  const std::string traversal = GENERATE(std::string("sweep"), std::string("rays"));
  const int samples = GENERATE(1, 3);
  INFO("render.traversal " << traversal << ", render.segment_samples " << samples);
  auto make = [&](const json& scene, std::vector<std::string> set = {}) {
    set.push_back("render.traversal=\"" + traversal + "\"");
    set.push_back("render.segment_samples=" + std::to_string(samples));
    return test::make_kernel(scene, set);
  };
  auto finite = [](const Image& img) {
    for (float v : img.rgba)
      if (!std::isfinite(v) || v < 0 || v > 1.0001f) return false;
    return true;
  };
  const json opaque_tf = {{"color", {{0, 1, 1, 1}, {2, 1, 1, 1}}}, {"opacity", {{0, 1}, {2, 1}}}};
  SECTION("a 2x2x2 volume (one cell)") {
    auto k = make(generated({{"generator", "marschner-lobb"}, {"size", {2, 2, 2}}},
                            {{"preset", "threshold"}, {"threshold", 0}}, 16, 16));
    const Image img = k->render_whole();
    CHECK(finite(img));
    CHECK(coverage(img) > 0.2);
  }
  SECTION("a 1-voxel-thick slab has no cells: empty image, no error") {
    auto k = make(generated({{"generator", "constant"}, {"size", {8, 8, 1}}, {"value", 1}}, opaque_tf, 16, 16));
    const Image img = k->render_whole();
    CHECK(finite(img));
    CHECK(coverage(img) == 0);
  }
  SECTION("one cell covering about 1000 pixels") {
    json s = generated({{"generator", "constant"}, {"size", {2, 2, 2}}, {"value", 1}},
                       {{"color", {{0, 1, 0.5, 0.25}, {2, 1, 0.5, 0.25}}}, {"opacity", {{0, 0.3}, {2, 0.3}}}}, 40, 40);
    auto k = make(s, {"camera.zoom=1.3"});
    const Image img = k->render_whole();
    CHECK(finite(img));
    std::size_t covered = 0;
    for (std::size_t i = 3; i < img.rgba.size(); i += 4) covered += img.rgba[i] > 0;
    CHECK(covered > 600);
    CHECK(covered < 1600);
    CHECK(same(img, k->render(pixels(40, 40, 1, 1))));
  }
  SECTION("the whole volume inside one pixel") {
    auto k = make(generated({{"generator", "marschner-lobb"}, {"size", {24, 24, 24}}},
                            {{"preset", "threshold"}, {"threshold", 0.2}, {"max_opacity", 0.9}}, 1, 1));
    const Image img = k->render_whole();
    CHECK(finite(img));
    CHECK(img.rgba[3] > 0);
  }
  SECTION("all transparent and all opaque") {
    auto t = make(generated({{"generator", "marschner-lobb"}, {"size", {12, 12, 12}}},
                            {{"preset", "threshold"}, {"threshold", 5}}, 16, 16));
    const Image ti = t->render_whole();
    CHECK(finite(ti));
    CHECK(coverage(ti) == 0);
    auto o = make(generated({{"generator", "constant"}, {"size", {6, 6, 6}}, {"value", 1}}, opaque_tf, 16, 16),
                  {"render.early_termination=0"});
    const Image oi = o->render_whole();
    CHECK(finite(oi));
    CHECK(oi.pixel(8, 8)[3] == 1.0f);
    CHECK(oi.pixel(8, 8)[0] == Approx(1.0).margin(1e-6));
  }
}

TEST_CASE("a constant cube has the exact answer C = L (1 - exp(-tau chord)) per pixel", "[stability][kernel]") {
  // tau constant, colour constant: the segment integral is exact, so the only error is the
  // rounding of ~3n segments accumulated in double: 1e-12 relative is generous for that.
  const double alpha = 0.2, L = 0.7;
  const double tau = -std::log1p(-alpha);
  json s = generated({{"generator", "constant"}, {"size", {9, 7, 5}}, {"value", 1}, {"spacing", {1, 1.25, 1.5}}},
                     {{"color", {{0, L, L, L}, {2, L, L, L}}}, {"opacity", {{0, alpha}, {2, alpha}}}}, 23, 19);
  // the same cube scaled to 1e6 world units (spacing and unit distance together): depths are
  // measured from the focal point or the eye, so precision does not depend on the scale
  const double big = 1e6 / 8;
  json huge = s;
  huge["volume"]["spacing"] = {big, 1.25 * big, 1.5 * big};
  huge["transfer_function"]["unit_distance"] = big;
  for (const auto& [proj, scene, scale] :
       {std::tuple{std::string("orthographic"), s, 1.0}, std::tuple{std::string("perspective"), s, 1.0},
        std::tuple{std::string("orthographic"), huge, big}, std::tuple{std::string("perspective"), huge, big}}) {
    INFO("projection " << proj << ", world scale " << scale);
    // segment_samples = 4 samples the (constant) field inside each segment: still exact
    const int samples = GENERATE(1, 4);
    INFO("render.segment_samples " << samples);
    auto k =
        test::make_kernel(scene, {"camera.projection=" + proj, "camera.azimuth=27", "camera.elevation=-33",
                                  "render.early_termination=0", "render.segment_samples=" + std::to_string(samples)});
    Image img = k->blank();
    std::vector<double> exact(static_cast<std::size_t>(23 * 19 * 4));
    k->frame->render({0, 0, 23, 19}, img, &exact);
    const auto e = k->volume->extent();
    int checked = 0;
    for (int y = 0; y < 19; ++y)
      for (int x = 0; x < 23; ++x) {
        const sweep::Ray r = k->camera->ray(x, y);
        double t0 = -1e300, t1 = 1e300;
        for (int a = 0; a < 3; ++a) {
          if (r.d[a] == 0) continue;
          double ta = -r.o[a] / r.d[a], tb = (e[a] - r.o[a]) / r.d[a];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
        }
        const double chord = t1 > t0 ? (t1 - t0) * r.d_length / scale : 0.0;  // in unit distances
        if (chord < 1e-6) continue;                                           // grazing rays: a chord of rounding size
        const double want = L * -std::expm1(-tau * chord);
        const double got = exact[(static_cast<std::size_t>(y) * 23 + x) * 4];
        INFO("pixel " << x << "," << y << " chord " << chord);
        REQUIRE(std::abs(got - want) <= 1e-12 * want);
        ++checked;
      }
    CHECK(checked > 100);
  }
}

TEST_CASE("segment_samples: tilings, shared bands and both traversals give the same bits", "[invariant][kernel]") {
  const json scene = generated({{"generator", "blobs"}, {"size", {20, 16, 12}}, {"spacing", {1, 1.5, 2}}},
                               {{"color", {{0, 1, 0.2, 0}, {0.5, 0, 1, 0.3}, {1, 1, 1, 1}}},
                                {"opacity", {{0, 0}, {0.2, 0}, {0.5, 0.8}, {0.8, 0.1}, {1.2, 0.9}}}},
                               61, 47);
  for (const auto& view : views()) {
    INFO("reproduce: blobs 20x16x12, 61x47, render.segment_samples=3, view " << view.name);
    auto with = [&](std::vector<std::string> extra) {
      auto s = view.set;
      s.push_back("render.segment_samples=3");
      s.insert(s.end(), extra.begin(), extra.end());
      return test::make_kernel(scene, s);
    };
    auto k = with({});
    const int w = k->width(), h = k->height();
    const Image whole = k->render_whole();
    CHECK(coverage(whole) > 0.01);
    // the knob changes the image, except along an axis, where the trilinear field is linear
    // on every ray (the samples then lie on the line, and differ from it only in double rounding)
    if (std::string_view(view.name) != "axis-aligned")
      CHECK_FALSE(same(whole, test::make_kernel(scene, view.set)->render_whole()));
    CHECK(same(whole, k->render(grid(w, h, 7, 13))));
    CHECK(same(whole, k->render(pixels(w, h, 16, 16))));
    CHECK(same(whole, render_banded(*k, grid(w, h, 2, 2), {1, 3, 2, 8})));
    Image oracle = k->blank();
    k->frame->render_oracle({0, 0, w, h}, oracle);
    CHECK(same(whole, oracle));
    CHECK(same(whole, with({"render.skip_empty=false"})->render(grid(w, h, 3, 5))));
    CHECK(same(whole, with({"render.traversal=\"rays\""})->render_whole()));
    CHECK(same(whole, with({"render.traversal=\"rays\"", "render.skip_empty=false"})->render(grid(w, h, 7, 13))));
  }
}

TEST_CASE("a grey transfer function composites one channel with the three channels' bits", "[invariant][kernel]") {
  // TransferFunction::grey() sends every pixel through a one-channel path (composite,
  // write_pixel). Its channel must be what the three-channel path computes for each: a
  // transfer function with the same red and green but another blue takes the general path,
  // and its red, green and alpha must be the grey image's to the bit (each channel's
  // arithmetic is its own). Several colour and opacity points, so that segments split; the
  // fill and sampled segments too.
  const json grey_c = {{0, 0, 0, 0}, {0.35, 0.3, 0.3, 0.3}, {0.6, 0.9, 0.9, 0.9}, {1, 1, 1, 1}};
  const json blue_c = {{0, 0, 0, 0.7}, {0.35, 0.3, 0.3, 0.1}, {0.6, 0.9, 0.9, 0.4}, {1, 1, 1, 0.2}};
  const json opacity = {{0, 0}, {0.2, 0}, {0.5, 0.8}, {0.8, 0.1}, {1.2, 0.9}};
  const json vol = {{"generator", "marschner-lobb"}, {"size", {17, 17, 17}}};
  const json grey = generated(vol, {{"color", grey_c}, {"opacity", opacity}}, 31, 23);
  const json blue = generated(vol, {{"color", blue_c}, {"opacity", opacity}}, 31, 23);
  CHECK(test::make_kernel(grey)->cls->transfer_function().grey());
  CHECK_FALSE(test::make_kernel(blue)->cls->transfer_function().grey());
  for (const auto& view : {views()[2], views()[3]})
    for (const char* extra : {"render.traversal=\"sweep\"", "render.traversal=\"rays\"", "render.termination_fill=true",
                              "render.segment_samples=2"}) {
      INFO("view " << view.name << ", " << extra);
      auto set = view.set;
      set.push_back(extra);
      set.push_back("render.early_termination=0.05");
      const Image a = test::make_kernel(grey, set)->render_whole(), b = test::make_kernel(blue, set)->render_whole();
      CHECK(coverage(a) > 0.01);
      std::size_t differ = 0, blue_differs = 0;
      for (std::size_t i = 0; i < a.rgba.size(); i += 4) {
        differ += std::memcmp(&a.rgba[i], &b.rgba[i], 2 * sizeof(float)) != 0 ||
                  std::memcmp(&a.rgba[i + 3], &b.rgba[i + 3], sizeof(float)) != 0;
        differ += a.rgba[i] != a.rgba[i + 1] || a.rgba[i] != a.rgba[i + 2];
        blue_differs += a.rgba[i + 2] != b.rgba[i + 2];
      }
      CHECK(differ == 0);
      CHECK(blue_differs > 0);  // the general path did run
    }
}

TEST_CASE("termination_fill: every path gives the same bits, stopped pixels opaque and closer to the reference",
          "[invariant][stability][kernel]") {
  // Early termination at 5% transmittance leaves up to 5% of each stopped pixel's light out;
  // the fill gives that remainder the stopping segment's colour. Where the material goes on
  // in the same colour (the bulk of a dense field) that is the light the pixel would have
  // gathered, so the colour error against the converged reference must fall (to 0.33-0.35 of
  // the stopped image's here; the bar is 0.5, where no fill at all reads 1); and the fill is
  // per pixel, so every tiling, band split and traversal gives the same bits.
  const json tf = {{"preset", "threshold"}, {"threshold", 0.2}, {"max_opacity", 0.9}};
  json scene = generated({{"generator", "marschner-lobb"}, {"size", {17, 17, 17}}}, tf, 31, 23);
  scene["render"] = {{"early_termination", 0.05}, {"termination_fill", true}};
  check_invariance(scene, "marschner-lobb 17^3, 31x23, early_termination 0.05, termination_fill", true);
  for (const auto& view : {views()[2], views()[3]}) {
    INFO("view " << view.name);
    auto fill = test::make_kernel(scene, view.set);
    auto stop_set = view.set;
    stop_set.push_back("render.termination_fill=false");
    auto stop = test::make_kernel(scene, stop_set);
    const Image a = fill->render_whole(), b = stop->render_whole();
    std::size_t stopped = 0;
    for (std::size_t i = 0; i < b.rgba.size(); i += 4) {
      const float alpha = b.rgba[i + 3];
      if (alpha > 0.95f + 1e-6f) {  // transmittance below 0.05: stopped (float rounding kept aside)
        ++stopped;
        CHECK(a.rgba[i + 3] == 1.0f);
        for (int c = 0; c < 3; ++c) CHECK(a.rgba[i + c] >= b.rgba[i + c]);
      } else if (alpha < 0.95f - 1e-6f) {  // never stopped: untouched
        CHECK(std::memcmp(&a.rgba[i], &b.rgba[i], 4 * sizeof(float)) == 0);
      }
    }
    INFO("stopped pixels " << stopped);
    CHECK(stopped > 50);
    Image ref = fill->blank();
    sweep::render_reference(*fill->cls, *fill->camera, {0, 0, fill->width(), fill->height()}, ref, 1.0 / 64);
    const double e_fill = sweep::compare_colour(a, ref).rmse, e_stop = sweep::compare_colour(b, ref).rmse;
    INFO("colour rmse against the reference: fill " << e_fill << ", stop " << e_stop);
    CHECK(e_fill < 0.5 * e_stop);
  }
}

TEST_CASE("segment_samples converges to the reference as it grows", "[stability][kernel]") {
  // Sampling the trilinear field (a cubic along the ray) n - 1 times inside each segment and
  // integrating the pieces linearly is a second-order rule: each doubling of n should divide
  // the error by about 4 (3.6-4.1 measured on the shared scenes). The bar is 2.5, so it fails
  // if the samples are misplaced (first order, 2x) or ignored (1x). The reference (step 1/64
  // cell, midpoint rule, second order too) is 16x finer than n = 4 on a cell-long segment.
  const json scene = generated({{"generator", "marschner-lobb"}, {"size", {17, 17, 17}}},
                               {{"preset", "threshold"}, {"threshold", 0.3}, {"max_opacity", 0.6}}, 48, 40);
  for (const auto& view : {views()[2], views()[3]}) {
    INFO("view " << view.name);
    auto set = view.set;
    set.push_back("render.early_termination=0");
    auto k = test::make_kernel(scene, set);
    Image ref = k->blank();
    sweep::render_reference(*k->cls, *k->camera, {0, 0, k->width(), k->height()}, ref, 1.0 / 64);
    double err[4];
    for (int i = 0; i < 4; ++i) {
      auto s = set;
      s.push_back("render.segment_samples=" + std::to_string(1 << i));
      err[i] = sweep::compare(test::make_kernel(scene, s)->render_whole(), ref).rmse;
    }
    INFO("rmse at 1, 2, 4, 8 samples: " << err[0] << " " << err[1] << " " << err[2] << " " << err[3]);
    CHECK(err[0] > 1e-4);  // the linear model's error is visible on this field
    CHECK(err[1] < err[0] / 2.5);
    CHECK(err[2] < err[1] / 2.5);
    CHECK(err[3] < err[2]);
  }
}

TEST_CASE("the sweep's fragment memory stays bounded", "[unit][kernel]") {
  auto k = test::make_kernel(generated({{"generator", "marschner-lobb"}, {"size", {48, 48, 48}}},
                                       {{"preset", "threshold"}, {"threshold", 0.0}, {"max_opacity", 0.05}}, 128, 128),
                             {"render.early_termination=0", "camera.azimuth=30", "camera.elevation=20"});
  Image img = k->blank();
  const auto c = k->frame->render({0, 0, 128, 128}, img);
  INFO("fragments " << c.fragments << ", peak pending " << c.peak_pending);
  CHECK(c.fragments > 300000);
  // Target z keeps only fragments that are not final yet, and a pixel composites when its
  // slots (16 to start with) are full: the peak is a couple of fragments per pixel, whatever
  // the depth (measured: 19.6k held at most against 426k produced, 1.2 per pixel; 24k with
  // 4 slots). Without target z a pixel would hold all of its 26 on average.
  CHECK(c.peak_pending < 2 * 128 * 128);
  CHECK(c.peak_pending * 10 < c.fragments);
  CHECK(c.points > 0);
  CHECK(c.faces > 0);
  CHECK(c.segments > 0);
}

TEST_CASE("point estimates come from one pass and track the real sweep", "[unit][kernel]") {
  auto k = test::make_kernel(sweep::default_scene_json());
  const auto tiles = grid(k->width(), k->height(), 4, 4);
  const auto est = k->frame->estimate_points(tiles);
  REQUIRE(est.size() == tiles.size());
  Image img = k->blank();
  double total = 0, max_est = 0;
  std::size_t argmax_est = 0, argmax_real = 0;
  std::uint64_t max_real = 0;
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    const auto c = k->frame->render(tiles[i], img);
    total += est[i];
    if (est[i] > max_est) {
      max_est = est[i];
      argmax_est = i;
    }
    if (c.points > max_real) {
      max_real = c.points;
      argmax_real = i;
    }
  }
  CHECK(total > 0);
  CHECK(argmax_est == argmax_real);  // the heaviest tile is found
}

TEST_CASE("a volume longer than the kernel's 2^20 - 1 samples per axis is refused by name", "[unit][kernel][errors]") {
  // The sweep keys vertices by 20-bit (i, j, k) fields; such a volume would alias keys.
  sweep::Volume v;
  v.dims = {(std::int64_t{1} << 20) + 1, 2, 2};
  v.samples.assign(static_cast<std::size_t>(v.count()), 1.0f);
  v.update_statistics();
  const auto tf = sweep::TransferFunction::threshold(0.5, 0.5, v.value_min, v.value_max);
  const sweep::Classification cls(v, tf);
  const auto b = sweep::bounds(v);
  const sweep::Camera cam(sweep::CameraSpec{}, b[0], b[1], 16, 16);
  CHECK_THROWS_WITH(sweep::Frame(cls, cam, sweep::RenderSettings{}),
                    Catch::Contains("1048577 samples along axis 0") && Catch::Contains("at most 1048575"));
}
