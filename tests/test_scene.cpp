// Scene files: the fixed keys, the errors that name the JSON path, --set overrides, the
// camera conventions of vtkCamera, and the shared scene files.
#include <catch2/catch.hpp>

#include <cmath>

#include "parz/base/error.hpp"
#include "parz/sweep/scene.hpp"
#include "support/support.hpp"

using namespace parz::sweep;
using Catch::Matchers::Contains;
using nlohmann::json;

namespace {
Scene parse(const json& j) { return parse_scene(j, ".", "s.json"); }
json base() { return {{"volume", {{"generator", "constant"}, {"size", {4, 4, 4}}}}}; }
}  // namespace

TEST_CASE("scene keys are validated with the JSON path of the bad key", "[unit][scene][errors]") {
  CHECK_NOTHROW(parse(base()));
  json j = base();
  j["camera"] = {{"azimut", 3}};
  CHECK_THROWS_WITH(parse(j), Contains("s.json: camera.azimut: unknown key (valid: projection, azimuth"));
  j = base();
  j["colour"] = 1;
  CHECK_THROWS_WITH(parse(j),
                    Contains("colour: unknown key (valid: volume, transfer_function, camera, image, render)"));
  j = base();
  j["camera"] = {{"azimuth", "abc"}};
  CHECK_THROWS_WITH(parse(j), Contains("camera.azimuth: expected a number, got \"abc\""));
  j = base();
  j["image"] = {{"width", 0}};
  CHECK_THROWS_WITH(parse(j), Contains("image.width: 0 is out of range 1..16384"));
  j = base();
  j["image"] = {{"height", 1e9}};
  CHECK_THROWS_WITH(parse(j), Contains("image.height"));
  CHECK_THROWS_WITH(parse(json::object()), Contains("volume: required"));
  CHECK_THROWS_WITH(parse({{"volume", {{"path", "a.raw"}, {"generator", "blobs"}}}}), Contains("exactly one of"));
  CHECK_THROWS_WITH(parse({{"volume", {{"generator", "cubes"}}}}),
                    Contains("unknown generator 'cubes' (valid: marschner-lobb"));
  j = base();
  j["transfer_function"] = {{"preset", "ramp"}};
  CHECK_THROWS_WITH(parse(j), Contains("unknown preset 'ramp'"));
  j["transfer_function"] = {{"color", {{0, 1, 1}}}, {"opacity", {{0, 1}}}};
  CHECK_THROWS_WITH(parse(j), Contains("transfer_function.color[0]: expected an array of 4 numbers"));
  j = base();
  j["render"] = {{"skip_empty", 1}};
  CHECK_THROWS_WITH(parse(j), Contains("render.skip_empty: expected true or false"));
  j["render"] = {{"segment_samples", 0}};
  CHECK_THROWS_WITH(parse(j), Contains("render.segment_samples: 0 is out of range 1..64"));
  j["render"] = {{"segment_samples", 2.5}};
  CHECK_THROWS_WITH(parse(j), Contains("render.segment_samples: expected an integer"));
  j["render"] = {{"traversal", "beams"}};
  CHECK_THROWS_WITH(parse(j), Contains("render.traversal: 'beams' (valid: sweep, rays)"));
  j["render"] = {{"termination_fill", "yes"}};
  CHECK_THROWS_WITH(parse(j), Contains("render.termination_fill: expected true or false"));
  j["render"] = {{"segment_samples", 4}, {"traversal", "rays"}, {"termination_fill", true}};
  CHECK(parse(j).render.segment_samples == 4);
  CHECK(parse(j).render.termination_fill);
  CHECK_FALSE(parse(base()).render.termination_fill);
  j = base();
  j["camera"] = {{"projection", "fisheye"}};
  CHECK_THROWS_WITH(parse(j), Contains("'fisheye' (valid: orthographic, perspective)"));
  CHECK_THROWS_WITH(TransferFunction({{0, 1, 1, 1}}, {{0, 1.5}}), Contains("alpha 1.500000 outside [0, 1]"));
}

TEST_CASE("scene overrides (--set) read values as JSON, else as strings", "[unit][scene]") {
  json j = base();
  apply_override(j, "camera.azimuth=37");
  apply_override(j, "camera.projection=perspective");
  apply_override(j, "render.skip_empty=false");
  apply_override(j, "volume.size=[5,6,7]");
  const Scene s = parse(j);
  CHECK(s.camera.azimuth == 37);
  CHECK(s.camera.perspective);
  CHECK_FALSE(s.render.skip_empty);
  CHECK(s.volume.size == std::array<std::int64_t, 3>{5, 6, 7});
  CHECK_THROWS_WITH(apply_override(j, "camera.azimuth"), Contains("expected key.path=value"));
  CHECK_THROWS_WITH(apply_override(j, "camera..x=1"), Contains("empty key"));
  apply_override(j, "camera.zoom=wide");
  CHECK_THROWS_WITH(parse(j), Contains("camera.zoom: expected a number, got \"wide\""));
}

TEST_CASE("the camera follows vtkCamera's conventions", "[unit][scene][camera]") {
  const Vec3 lo{0, 0, 0}, hi{10, 20, 30};
  const Camera front(CameraSpec{}, lo, hi, 100, 50);
  CHECK(front.dop()[2] == Approx(-1));
  CHECK(front.right()[0] == Approx(1));
  CHECK(front.up()[1] == Approx(1));
  const auto c = front.project({5, 10, 15});
  CHECK(c[0] == Approx(50));
  CHECK(c[1] == Approx(25));
  CHECK(front.project({5, 20, 15})[1] < 25);  // +y is up: row 0 is the top
  CHECK(front.parallel_scale() == Approx(0.5 * std::sqrt(100.0 + 400 + 900)));
  CameraSpec az;
  az.azimuth = 90;  // the eye moves to +x, looking down -x, right = -z
  const Camera side(az, lo, hi, 100, 50);
  CHECK(side.dop()[0] == Approx(-1));
  CHECK(side.right()[2] == Approx(-1));
  CameraSpec el;
  el.elevation = 30;  // the eye moves up: looking down
  const Camera above(el, lo, hi, 100, 50);
  CHECK(above.dop()[1] == Approx(-0.5));
  CHECK(above.up()[1] > 0.8);
  el.elevation = 90;
  CHECK_THROWS_WITH(Camera(el, lo, hi, 10, 10), Contains("parallel to view-up"));
  CameraSpec p;
  p.perspective = true;
  const Camera persp(p, lo, hi, 64, 64);
  CHECK(std::abs(persp.depth(persp.eye())) < 1e-12);
  const Ray r = persp.ray(0, 0);
  CHECK(r.d[0] * persp.dop()[0] + r.d[1] * persp.dop()[1] + r.d[2] * persp.dop()[2] == Approx(1));
  p.distance = 5;
  CHECK_THROWS_WITH(Camera(p, lo, hi, 10, 10), Contains("camera.distance"));
}

TEST_CASE("the shared scene files parse and load", "[data][scene]") {
  const auto dir = parz::test::data_dir();
  if (!dir) {
    parz::test::skip(std::string("no dataset directory at ") + PARZ_DEFAULT_DATA_DIR + " (set PARZ_DATA_DIR)");
    return;
  }
  const auto scenes = dir->parent_path() / "scenes";
  for (const char* name : {"fuel.json", "lobster.json", "cthead.json", "mri_head.json"}) {
    INFO(name);
    const Scene s = load_scene(scenes / name);
    CHECK(s.width == 512);
    CHECK(s.camera.azimuth == 30);
    const Volume v = load_volume(s);
    CHECK(v.count() > 0);
    const TransferFunction tf = make_transfer_function(s, v);
    CHECK(tf.tau(v.value_max) > 0);
    CHECK(tf.tau(v.value_min) == 0);
  }
}

TEST_CASE("a bare volume's scene: Otsu's threshold between its classes, the shared scenes' view", "[unit][scene]") {
  Volume v;
  v.dims = {4, 4, 4};
  v.type = VoxelType::uint8;
  v.samples.assign(64, 10.0f);
  for (std::size_t i = 0; i < 24; ++i) v.samples[i] = 200.0f;  // two classes, nothing between
  v.update_statistics();
  // every split between 10 and 200 separates them equally well: the middle of that run
  CHECK(otsu_threshold(v) == Approx(105.0));
  // three classes 0, 100 and 110 in equal parts: the split puts the close pair together
  std::vector<float> three;
  for (int i = 0; i < 64; ++i) three.push_back(i % 3 == 0 ? 0.0f : i % 3 == 1 ? 100.0f : 110.0f);
  v.samples = three;
  v.update_statistics();
  const double t = otsu_threshold(v);
  CHECK(t > 0);
  CHECK(t < 100);
  // float data: bins over the range; one value only: no split, the value itself
  v.type = VoxelType::float32;
  v.samples.assign(64, 0.25f);
  v.update_statistics();
  CHECK(otsu_threshold(v) == 0.25);
  for (std::size_t i = 0; i < 32; ++i) v.samples[i] = 0.75f;
  v.update_statistics();
  CHECK(otsu_threshold(v) > 0.25);
  CHECK(otsu_threshold(v) < 0.75);
  // the scene: parseable, the volume by absolute path, the threshold a number for float data
  const json j = scene_for_volume("rel/v_4x4x4_float32.raw", v);
  CHECK(std::filesystem::path(j["volume"]["path"].get<std::string>()).is_absolute());
  CHECK(j["transfer_function"]["threshold"].get<double>() == Approx(otsu_threshold(v)).epsilon(1e-3));
  CHECK(j["camera"]["azimuth"] == 30);
  CHECK_NOTHROW(parse_scene(j, ".", "volume scene"));
  CHECK(is_volume_path("a.nhdr"));
  CHECK(is_volume_path("dir/head.nii.gz"));
  CHECK(is_volume_path("x_2x2x2_uint8.raw"));
  CHECK_FALSE(is_volume_path("scene.json"));
  CHECK_FALSE(is_volume_path("archive.tar.gz"));
}
