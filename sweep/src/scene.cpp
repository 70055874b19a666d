#include "parz/sweep/scene.hpp"

#include <cmath>
#include <fstream>
#include <set>

#include "parz/base/error.hpp"
#include "parz/sweep/generators.hpp"
#include "parz/base/json_input.hpp"
#include "parz/sweep/volume_io.hpp"

namespace parz::sweep {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

struct Ctx {
  std::string source;
  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw InputError(source + ": " + path + ": " + what);
  }
  void keys(const json& obj, const std::string& path, const std::vector<std::string>& valid) const {
    if (!obj.is_object()) fail(path, "expected an object, got " + short_dump(obj));
    for (const auto& [k, v] : obj.items()) {
      bool ok = false;
      for (const auto& name : valid) ok = ok || name == k;
      if (!ok) {
        std::string list;
        for (const auto& name : valid) list += (list.empty() ? "" : ", ") + name;
        fail(path.empty() ? short_text(k) : path + "." + short_text(k), "unknown key (valid: " + list + ")");
      }
    }
  }
  /// A number, or `def` when absent; null is an error unless `null_ok` (it then means `def`).
  double number(const json& obj, const std::string& path, const std::string& key, double def,
                bool null_ok = false) const {
    if (!obj.contains(key) || (null_ok && obj[key].is_null())) return def;
    const json& v = obj[key];
    if (!v.is_number()) fail(path + "." + key, "expected a number, got " + short_dump(v));
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail(path + "." + key, "must be finite");
    return d;
  }
  std::int64_t integer(const json& obj, const std::string& path, const std::string& key, std::int64_t def,
                       std::int64_t lo, std::int64_t hi) const {
    if (!obj.contains(key)) return def;
    const json& v = obj[key];
    if (!v.is_number_integer() && !(v.is_number() && v.get<double>() == std::floor(v.get<double>())))
      fail(path + "." + key, "expected an integer, got " + short_dump(v));
    const double d = v.get<double>();
    if (d < static_cast<double>(lo) || d > static_cast<double>(hi))
      fail(path + "." + key, short_dump(v) + " is out of range " + std::to_string(lo) + ".." + std::to_string(hi));
    return static_cast<std::int64_t>(d);
  }
  bool boolean(const json& obj, const std::string& path, const std::string& key, bool def) const {
    if (!obj.contains(key)) return def;
    if (!obj[key].is_boolean()) fail(path + "." + key, "expected true or false, got " + short_dump(obj[key]));
    return obj[key].get<bool>();
  }
  std::string string(const json& obj, const std::string& path, const std::string& key, const std::string& def) const {
    if (!obj.contains(key)) return def;
    if (!obj[key].is_string()) fail(path + "." + key, "expected a string, got " + short_dump(obj[key]));
    return obj[key].get<std::string>();
  }
  std::vector<double> numbers(const json& v, const std::string& path, std::size_t n) const {
    if (!v.is_array() || v.size() != n)
      fail(path, "expected an array of " + std::to_string(n) + " numbers, got " + short_dump(v));
    std::vector<double> out;
    for (std::size_t i = 0; i < n; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
        fail(path + "[" + std::to_string(i) + "]", "expected a finite number, got " + short_dump(v[i]));
      out.push_back(v[i].get<double>());
    }
    return out;
  }
};

const std::vector<std::string>& generator_names() {
  static const std::vector<std::string> n = {"marschner-lobb", "blobs", "constant", "checkerboard", "shell"};
  return n;
}

std::vector<std::string> generator_keys(const std::string& g) {
  std::vector<std::string> k = {"generator", "size", "spacing"};
  if (g == "marschner-lobb") k.insert(k.end(), {"fM", "alpha"});
  if (g == "blobs") k.insert(k.end(), {"blobs"});
  if (g == "constant") k.insert(k.end(), {"value"});
  if (g == "checkerboard") k.insert(k.end(), {"period", "low", "high"});
  if (g == "shell") k.insert(k.end(), {"radius", "thickness"});
  return k;
}

void parse_tf(const Ctx& c, const json& tf) {
  if (!tf.is_object()) c.fail("transfer_function", "expected an object");
  if (tf.contains("preset")) {
    c.keys(tf, "transfer_function", {"preset", "threshold", "max_opacity", "unit_distance"});
    const std::string p = c.string(tf, "transfer_function", "preset", "");
    if (p != "threshold") c.fail("transfer_function.preset", "unknown preset '" + p + "' (valid: threshold)");
    if (!tf.contains("threshold")) c.fail("transfer_function.threshold", "required by the threshold preset");
    c.number(tf, "transfer_function", "threshold", 0, /*null_ok=*/true);  // null: the data's minimum
    const double mo = c.number(tf, "transfer_function", "max_opacity", 0.5);
    if (mo < 0 || mo > 1) c.fail("transfer_function.max_opacity", "must be in [0, 1]");
  } else {
    c.keys(tf, "transfer_function", {"color", "opacity", "unit_distance"});
    for (const char* key : {"color", "opacity"}) {
      const std::string path = std::string("transfer_function.") + key;
      if (!tf.contains(key)) c.fail(path, "required (or give \"preset\")");
      if (!tf[key].is_array() || tf[key].empty()) c.fail(path, "expected a non-empty array of control points");
      const std::size_t n = std::string(key) == "color" ? 4 : 2;
      for (std::size_t i = 0; i < tf[key].size(); ++i) c.numbers(tf[key][i], path + "[" + std::to_string(i) + "]", n);
    }
  }
  const double unit = c.number(tf, "transfer_function", "unit_distance", 1.0);
  if (!(unit > 0)) c.fail("transfer_function.unit_distance", "must be positive");
}

// volume.dims/type/endian/byte_offset: the layout of a raw file whose name does not carry it.
void parse_raw_layout(const Ctx& c, const json& v, VolumeSpec& spec) {
  const bool any = v.contains("dims") || v.contains("type") || v.contains("endian") || v.contains("byte_offset");
  if (!any) return;
  const std::string ext = spec.path.extension().string();
  if (ext == ".nhdr" || ext == ".nrrd")
    c.fail("volume", "dims, type, endian and byte_offset are for raw files; a NRRD header gives its own");
  spec.has_layout = true;
  if (v.contains("dims")) {
    const auto d = c.numbers(v["dims"], "volume.dims", 3);
    std::array<std::int64_t, 3> dims{};
    for (int a = 0; a < 3; ++a) {
      if (d[a] < 1 || d[a] > 1e9 || d[a] != std::floor(d[a]))
        c.fail("volume.dims[" + std::to_string(a) + "]", "must be an integer in 1..1e9");
      dims[a] = static_cast<std::int64_t>(d[a]);
    }
    spec.layout.dims = dims;
  }
  if (v.contains("type")) {
    const std::string t = c.string(v, "volume", "type", "");
    const auto type = parse_voxel_type(t);
    if (!type) c.fail("volume.type", "'" + short_text(t) + "' (valid: uint8, uint16, int16, float32)");
    spec.layout.type = *type;
  }
  const std::string e = c.string(v, "volume", "endian", "little");
  if (e != "little" && e != "big") c.fail("volume.endian", "'" + short_text(e) + "' (valid: little, big)");
  spec.layout.endian = e == "big" ? Endian::big : Endian::little;
  spec.layout.byte_offset =
      static_cast<std::uint64_t>(c.integer(v, "volume", "byte_offset", 0, 0, std::int64_t{1} << 50));
}

}  // namespace

json read_scene_json(const fs::path& path) { return read_json_file(path, "scene file"); }

Scene load_scene(const fs::path& path) {
  return parse_scene(read_scene_json(path), fs::absolute(path).parent_path(), path.string());
}

Scene parse_scene(const json& j, const fs::path& base_dir, const std::string& source) {
  const Ctx c{source};
  Scene s;
  s.source = source;
  c.keys(j, "", {"volume", "transfer_function", "camera", "image", "render"});
  if (!j.contains("volume")) c.fail("volume", "required");

  const json& v = j["volume"];
  if (!v.is_object()) c.fail("volume", "expected an object");
  if (v.contains("path") == v.contains("generator")) c.fail("volume", "give exactly one of \"path\" or \"generator\"");
  if (v.contains("path")) {
    c.keys(v, "volume", {"path", "spacing", "non_finite", "dims", "type", "endian", "byte_offset"});
    const std::string p = c.string(v, "volume", "path", "");
    if (p.empty()) c.fail("volume.path", "must not be empty");
    if (p.find('\0') != std::string::npos) c.fail("volume.path", "contains a NUL byte");
    s.volume.path = fs::path(p).is_absolute() ? fs::path(p) : base_dir / p;
    const std::string nf = c.string(v, "volume", "non_finite", "reject");
    if (nf != "reject" && nf != "transparent")
      c.fail("volume.non_finite", "'" + short_text(nf) + "' (valid: reject, transparent)");
    s.volume.non_finite = nf == "transparent" ? NonFinitePolicy::transparent : NonFinitePolicy::reject;
    parse_raw_layout(c, v, s.volume);
  } else {
    const std::string g = c.string(v, "volume", "generator", "");
    bool known = false;
    std::string list;
    for (const auto& n : generator_names()) {
      known = known || n == g;
      list += (list.empty() ? "" : ", ") + n;
    }
    if (!known) c.fail("volume.generator", "unknown generator '" + g + "' (valid: " + list + ")");
    c.keys(v, "volume", generator_keys(g));
    s.volume.generator = g;
    s.volume.params = v;
    if (v.contains("size")) {
      const auto sz = c.numbers(v["size"], "volume.size", 3);
      for (int a = 0; a < 3; ++a) {
        if (sz[a] < 1 || sz[a] > 4096 || sz[a] != std::floor(sz[a]))
          c.fail("volume.size[" + std::to_string(a) + "]", "must be an integer in 1..4096");
        s.volume.size[a] = static_cast<std::int64_t>(sz[a]);
      }
    }
    if (g == "blobs" && v.contains("blobs")) {
      if (!v["blobs"].is_array() || v["blobs"].empty()) c.fail("volume.blobs", "expected a non-empty array");
      for (std::size_t i = 0; i < v["blobs"].size(); ++i) {
        const std::string p = "volume.blobs[" + std::to_string(i) + "]";
        c.keys(v["blobs"][i], p, {"centre", "sigma", "amplitude"});
        c.numbers(v["blobs"][i].value("centre", json()), p + ".centre", 3);
        if (!(c.number(v["blobs"][i], p, "sigma", 0.1) > 0)) c.fail(p + ".sigma", "must be positive");
        c.number(v["blobs"][i], p, "amplitude", 1);
      }
    }
    for (const char* k : {"fM", "alpha", "value", "low", "high", "radius", "thickness"}) c.number(v, "volume", k, 0);
    if (g == "checkerboard") c.integer(v, "volume", "period", 4, 1, 4096);
    if (g == "shell" && !(c.number(v, "volume", "thickness", 0.1) > 0)) c.fail("volume.thickness", "must be positive");
  }
  if (v.contains("spacing")) {
    const auto sp = c.numbers(v["spacing"], "volume.spacing", 3);
    for (int a = 0; a < 3; ++a) {
      if (!(sp[a] >= kMinSpacing && sp[a] <= kMaxSpacing))
        c.fail("volume.spacing[" + std::to_string(a) + "]", "must lie in 1e-12..1e12");
      s.volume.spacing[a] = sp[a];
    }
    s.volume.has_spacing = true;
  }

  s.transfer_function =
      j.contains("transfer_function") ? j["transfer_function"] : json{{"preset", "threshold"}, {"threshold", nullptr}};
  if (j.contains("transfer_function")) parse_tf(c, s.transfer_function);

  if (j.contains("camera")) {
    const json& cam = j["camera"];
    c.keys(cam, "camera", {"projection", "azimuth", "elevation", "roll", "zoom", "view_angle", "distance"});
    const std::string proj = c.string(cam, "camera", "projection", "orthographic");
    if (proj != "orthographic" && proj != "perspective")
      c.fail("camera.projection", "'" + short_text(proj) + "' (valid: orthographic, perspective)");
    s.camera.perspective = proj == "perspective";
    s.camera.azimuth = c.number(cam, "camera", "azimuth", 0);
    s.camera.elevation = c.number(cam, "camera", "elevation", 0);
    s.camera.roll = c.number(cam, "camera", "roll", 0);
    s.camera.zoom = c.number(cam, "camera", "zoom", 1);
    if (!(s.camera.zoom > 0)) c.fail("camera.zoom", "must be positive");
    s.camera.view_angle = c.number(cam, "camera", "view_angle", 30);
    if (!(s.camera.view_angle > 0 && s.camera.view_angle < 180)) c.fail("camera.view_angle", "must be in (0, 180)");
    if (cam.contains("distance") && !cam["distance"].is_null()) {
      s.camera.distance = c.number(cam, "camera", "distance", 0);
      if (!(*s.camera.distance > 0)) c.fail("camera.distance", "must be positive");
    }
  }
  if (j.contains("image")) {
    c.keys(j["image"], "image", {"width", "height", "background"});
    if (j["image"].contains("background")) {
      const auto bg = c.numbers(j["image"]["background"], "image.background", 3);
      for (int k = 0; k < 3; ++k) {
        if (bg[k] < 0 || bg[k] > 1) c.fail("image.background[" + std::to_string(k) + "]", "must be in [0, 1]");
        s.background[k] = static_cast<float>(bg[k]);
      }
    }
    s.width = static_cast<int>(c.integer(j["image"], "image", "width", 512, 1, kMaxImageSide));
    s.height = static_cast<int>(c.integer(j["image"], "image", "height", 512, 1, kMaxImageSide));
  }
  if (j.contains("render")) {
    c.keys(j["render"], "render",
           {"early_termination", "termination_fill", "skip_empty", "traversal", "segment_samples"});
    s.render.early_termination = c.number(j["render"], "render", "early_termination", 1e-4);
    if (s.render.early_termination < 0 || s.render.early_termination >= 1)
      c.fail("render.early_termination", "must be in [0, 1)");
    s.render.termination_fill = c.boolean(j["render"], "render", "termination_fill", false);
    s.render.skip_empty = c.boolean(j["render"], "render", "skip_empty", true);
    const std::string tr = c.string(j["render"], "render", "traversal", "sweep");
    if (tr != "sweep" && tr != "rays") c.fail("render.traversal", "'" + short_text(tr) + "' (valid: sweep, rays)");
    s.render.traversal = tr == "rays" ? Traversal::rays : Traversal::sweep;
    s.render.segment_samples = static_cast<int>(c.integer(j["render"], "render", "segment_samples", 1, 1, 64));
  }
  return s;
}

void apply_override(json& j, const std::string& assignment, const std::string& label) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError(label + " " + short_text(assignment) + ": expected key.path=value (e.g. camera.azimuth=37)");
  const std::string key = assignment.substr(0, eq), text = assignment.substr(eq + 1);
  json value;
  if (!json::accept(text)) {
    value = text;  // not JSON: a plain string
  } else {
    value = parse_json(text, label + " " + short_text(key));  // depth, duplicates and 1e999 refused with the key
  }
  json* node = &j;
  std::size_t pos = 0;
  while (true) {
    const auto dot = key.find('.', pos);
    const std::string part = key.substr(pos, dot == std::string::npos ? std::string::npos : dot - pos);
    if (part.empty())
      throw InputError(label + " " + short_text(assignment) + ": empty key in '" + short_text(key) + "'");
    if (!node->is_object())
      throw InputError(label + " " + short_text(assignment) + ": '" + short_text(key.substr(0, pos ? pos - 1 : 0)) +
                       "' is not an object");
    if (dot == std::string::npos) {
      (*node)[part] = value;
      return;
    }
    node = &(*node)[part];
    if (node->is_null()) *node = json::object();
    pos = dot + 1;
  }
}

Volume load_volume(const Scene& s) {
  Volume v;
  const auto& spec = s.volume;
  if (!spec.path.empty()) {
    LoadOptions opts;
    opts.non_finite = spec.non_finite;
    v = spec.has_layout ? read_raw(spec.path, spec.layout, opts) : read_volume(spec.path, opts);
  } else {
    const json& p = spec.params;
    auto num = [&](const char* k, double d) { return p.contains(k) ? p[k].get<double>() : d; };
    const auto& g = spec.generator;
    if (g == "marschner-lobb") v = marschner_lobb(spec.size, num("fM", 6.0), num("alpha", 0.25));
    else if (g == "constant") v = constant_cube(spec.size, num("value", 1.0));
    else if (g == "checkerboard")
      v = checkerboard(spec.size, static_cast<std::int64_t>(num("period", 4)), num("low", 0), num("high", 1));
    else if (g == "shell") v = spherical_shell(spec.size, num("radius", 0.7), num("thickness", 0.1));
    else {
      std::vector<Blob> blobs = default_blobs();
      if (p.contains("blobs")) {
        blobs.clear();
        for (const auto& b : p["blobs"])
          blobs.push_back({{b["centre"][0].get<double>(), b["centre"][1].get<double>(), b["centre"][2].get<double>()},
                           b.value("sigma", 0.1),
                           b.value("amplitude", 1.0)});
      }
      v = gaussian_blobs(spec.size, blobs);
    }
  }
  if (spec.has_spacing) v.spacing = spec.spacing;
  return v;
}

TransferFunction make_transfer_function(const Scene& s, const Volume& v) {
  const json& tf = s.transfer_function;
  const double unit = tf.contains("unit_distance") ? tf["unit_distance"].get<double>() : 1.0;
  if (tf.contains("preset")) {
    const double t = tf["threshold"].is_null() ? v.value_min : tf["threshold"].get<double>();
    return TransferFunction::threshold(t, tf.value("max_opacity", 0.5), v.value_min, v.value_max, unit);
  }
  std::vector<TransferFunction::ColorPoint> color;
  std::vector<TransferFunction::OpacityPoint> opacity;
  for (const auto& c : tf["color"]) color.push_back({c[0], c[1], c[2], c[3]});
  for (const auto& o : tf["opacity"]) opacity.push_back({o[0], o[1]});
  return TransferFunction(std::move(color), std::move(opacity), unit);
}

std::array<Vec3, 2> bounds(const Volume& v) {
  const auto e = v.extent();
  return {Vec3{0, 0, 0}, Vec3{e[0], e[1], e[2]}};
}

json default_scene_json() {
  return json{{"volume", {{"generator", "blobs"}, {"size", {96, 96, 96}}}},
              {"transfer_function", {{"preset", "threshold"}, {"threshold", 0.08}, {"max_opacity", 0.35}}},
              {"camera", {{"projection", "orthographic"}, {"azimuth", 30}, {"elevation", 20}}},
              {"image", {{"width", 384}, {"height", 384}}},
              {"render",
               {{"early_termination", 1e-4},
                {"termination_fill", false},
                {"skip_empty", true},
                {"traversal", "sweep"},
                {"segment_samples", 1}}}};
}

}  // namespace parz::sweep
