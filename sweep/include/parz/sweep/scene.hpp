// Scene: volume, transfer function, camera, image size and render settings, loadable from
// JSON with fixed keys (../shared/scenes and the VTK peer script use them):
//   volume             {"path", "spacing"?, "non_finite"?, raw layout?} or {"generator", "size", params..., "spacing"?}
//                      raw layout (a raw file not named name_XxYxZ_type.raw):
//                      "dims": [x,y,z], "type", "endian" (little|big), "byte_offset"
//   transfer_function  {"color": [[s,r,g,b]...], "opacity": [[s,a]...], "unit_distance"?}
//                      or {"preset": "threshold", "threshold", "max_opacity"?, "unit_distance"?}
//   camera             {"projection", "azimuth", "elevation", "roll", "zoom", "view_angle", "distance"}
//   image              {"width", "height", "background"?: [r,g,b] in 0..1, default black}
//   render             {"early_termination", "termination_fill", "skip_empty", "traversal",
//                       "segment_samples"}
// Paths are relative to the scene file. Unknown keys and bad values are InputErrors naming
// the file and the JSON path of the key, and listing the valid keys.
#pragma once
#include <array>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "parz/sweep/camera.hpp"
#include "parz/sweep/transfer_function.hpp"
#include "parz/sweep/volume.hpp"
#include "parz/sweep/volume_io.hpp"

namespace parz::sweep {

struct VolumeSpec {
  std::filesystem::path path;  ///< resolved against the scene's directory; empty for generators
  std::string generator;       ///< marschner-lobb, blobs, constant, checkerboard, shell
  nlohmann::json params;       ///< the generator's parameters as given (validated)
  std::array<std::int64_t, 3> size{64, 64, 64};
  bool has_spacing = false;
  std::array<double, 3> spacing{1, 1, 1};
  NonFinitePolicy non_finite = NonFinitePolicy::reject;
  bool has_layout = false;  ///< volume.dims/type/endian/byte_offset given for a raw file
  RawLayout layout;
};

/// How a frame finds each pixel's fragments; both give the same bits (docs/kernel.md).
enum class Traversal {
  sweep,  ///< RZSweep: shafts, a depth-sorted vertex sweep, faces projected (the thesis's)
  rays,   ///< each pixel's ray walks the grid planes it crosses, axis by axis, merged in order
};

struct RenderSettings {
  double early_termination = 1e-4;  ///< stop a pixel once transmittance < this; 0 disables
  /// render.termination_fill: a pixel stopped by early termination gives its remaining
  /// transmittance the colour of the segment that stopped it (emitted colour per opacity) and
  /// becomes opaque, the expected remainder where the material goes on; false (the default)
  /// leaves the remainder dark and transparent. Per pixel: both traversals and every tiling
  /// give the same bits either way.
  bool termination_fill = false;
  bool skip_empty = true;                  ///< exact empty-space skipping (no pixel changes)
  Traversal traversal = Traversal::sweep;  ///< render.traversal: "sweep" | "rays"
  /// render.segment_samples: 1 = the scalar linear between a segment's two crossings (the
  /// thesis's model); n > 1 = the trilinear field sampled at n - 1 depths inside it (1..64)
  int segment_samples = 1;
};

struct Scene {
  VolumeSpec volume;
  nlohmann::json transfer_function;  ///< validated; built against the data range by make_transfer_function
  CameraSpec camera;
  int width = 512, height = 512;
  std::array<float, 3> background{0, 0, 0};  ///< image.background: what a PNG is composited over
  RenderSettings render;
  std::string source;  ///< file name or "<built-in>", used in messages
};

constexpr int kMaxImageSide = 16384;

/// Read and validate a scene file.
Scene load_scene(const std::filesystem::path& path);
/// Read the JSON of a scene file (before overrides); InputError on malformed JSON.
nlohmann::json read_scene_json(const std::filesystem::path& path);
/// Validate a scene given as JSON; `base_dir` resolves relative volume paths.
Scene parse_scene(const nlohmann::json& j, const std::filesystem::path& base_dir, const std::string& source);
/// Apply "key.path=value": the value is read as JSON (numbers, true/false, arrays, objects)
/// and otherwise taken as a string. Validation happens in parse_scene.
void apply_override(nlohmann::json& j, const std::string& assignment, const std::string& label = "--set");

/// Load or generate the scene's volume (spacing override applied).
Volume load_volume(const Scene& scene);
/// Build the transfer function (presets need the volume's value range).
TransferFunction make_transfer_function(const Scene& scene, const Volume& volume);
/// The world-space bounding box of the volume.
std::array<Vec3, 2> bounds(const Volume& v);

/// The built-in default scene: an off-centre cluster of Gaussian blobs (real load imbalance).
nlohmann::json default_scene_json();

/// Whether `path` names a volume file rather than a scene (by extension: .nrrd, .nhdr, .mhd,
/// .mha, .vti, .nii, .nii.gz, .hdr, .raw).
bool is_volume_path(const std::filesystem::path& path);
/// Otsu's threshold of the finite samples' histogram (`bins` bins over the value range, or one
/// per value for integer data of fewer values): the value that best splits them in two.
double otsu_threshold(const Volume& volume, int bins = 256);
/// The scene `render VOLUME` uses: the volume by absolute path, a threshold transfer function
/// at Otsu's threshold (max opacity 0.5), the shared scenes' camera (orthographic, azimuth 30,
/// elevation 20), 512x512, early termination 1e-4 and empty-space skipping.
nlohmann::json scene_for_volume(const std::filesystem::path& path, const Volume& volume);
/// The same, reading the volume (InputError naming the file).
nlohmann::json scene_for_volume(const std::filesystem::path& path);

}  // namespace parz::sweep
