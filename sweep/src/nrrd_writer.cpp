// `parzsweep convert`: any volume we read, written as NRRD (detached .nhdr + .raw, or one
// .nrrd), in its own sample type, little-endian, with its spacings. Both files are staged and
// committed together (output.hpp).
#include <cstring>
#include <optional>

#include "io_util.hpp"
#include "parz/base/error.hpp"
#include "parz/base/output.hpp"
#include "parz/sweep/volume_io.hpp"

namespace parz::sweep {
namespace fs = std::filesystem;

namespace {
std::string nrrd_type(VoxelType t) {
  switch (t) {
    case VoxelType::uint8: return "uint8";
    case VoxelType::uint16: return "uint16";
    case VoxelType::int16: return "int16";
    case VoxelType::float32: return "float";
  }
  return "float";
}

std::string encode(const Volume& v) {
  const std::size_t vb = voxel_bytes(v.type);
  std::string out(v.samples.size() * vb, '\0');
  for (std::size_t i = 0; i < v.samples.size(); ++i) {
    const float s = v.samples[i];
    char* p = out.data() + i * vb;
    switch (v.type) {  // samples were decoded from this type, so the casts are exact
      case VoxelType::uint8: {
        const auto u = static_cast<std::uint8_t>(s);
        std::memcpy(p, &u, 1);
        break;
      }
      case VoxelType::uint16: {
        const auto u = static_cast<std::uint16_t>(s);
        std::memcpy(p, &u, 2);
        break;
      }
      case VoxelType::int16: {
        const auto u = static_cast<std::int16_t>(s);
        std::memcpy(p, &u, 2);
        break;
      }
      case VoxelType::float32: std::memcpy(p, &s, 4); break;
    }
  }
  return out;
}
}  // namespace

void write_nrrd(const Volume& v, const fs::path& path) {
  const std::string ext = path.extension().string();
  if (ext != ".nhdr" && ext != ".nrrd")
    throw OutputError(path.string() + ": unsupported extension '" + ext +
                      "' (valid: .nhdr with a .raw beside it, .nrrd)");
  const bool detached = ext == ".nhdr";
  fs::path raw = path;
  raw.replace_extension(".raw");
  std::string origin = v.origin;  // a comment line: a newline in the source path must not end it
  for (char& c : origin)
    if (c == '\n' || c == '\r') c = ' ';
  std::string header = "NRRD0004\n# written by parzsweep convert from " + origin + "\ntype: " + nrrd_type(v.type) +
                       "\ndimension: 3\nsizes: " + std::to_string(v.dims[0]) + " " + std::to_string(v.dims[1]) + " " +
                       std::to_string(v.dims[2]) + "\nspacings: " + io::gfmt(v.spacing[0]) + " " +
                       io::gfmt(v.spacing[1]) + " " + io::gfmt(v.spacing[2]) + "\nencoding: raw\n";
  if (voxel_bytes(v.type) > 1) header += "endian: little\n";
  if (detached) header += "data file: " + raw.filename().string() + "\n";
  header += "\n";
  StagedFile h(path);
  h.write(header);
  std::optional<StagedFile> data;
  if (detached) {
    data.emplace(raw);
    data->write(encode(v));
  } else {
    h.write(encode(v));
  }
  commit_all({data ? &*data : nullptr, &h});
}

}  // namespace parz::sweep
