// MetaImage (ITK's .mhd header + data file, or .mha with the data attached).
//
// Written here rather than through ITK: Debian's libinsighttoolkit5-dev pulls in hundreds of
// megabytes for a format that is a dozen "Key = Value" lines, and ITK's MetaIO reads the
// whole data block before a caller can apply a memory limit. The subset accepted is what ITK,
// 3D Slicer and SimpleITK write for a scalar 3-D image: NDims 3, one channel, an identity
// (or absent) TransformMatrix, raw or zlib-compressed data in one file.
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>

#include "io_util.hpp"
#include "parz/base/json_input.hpp"
#include "parz/sweep/volume_io.hpp"

namespace parz::sweep {
namespace fs = std::filesystem;
using namespace io;

Volume read_metaimage(const fs::path& path, const LoadOptions& options) {
  const std::string what = path.string();
  const std::uint64_t file_size = file_size_or_fail(what, path);
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(what, "cannot open file");
  std::map<std::string, std::pair<std::string, int>> fields;  // key -> (value, line)
  std::uint64_t consumed = 0;
  int lineno = 0;
  std::string line;
  bool data_key = false;
  while (std::getline(in, line)) {
    consumed += line.size() + (in.eof() ? 0 : 1);
    ++lineno;
    if (consumed > (1u << 20))
      fail(what, "header longer than 1 MiB without ElementDataFile; is this a MetaImage file?");
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (trim(line).empty()) continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos)
      fail(what, "line " + std::to_string(lineno) + ": '" + short_text(line) + "' is not 'Key = Value'");
    const std::string key = trim(line.substr(0, eq));
    if (fields.count(key)) fail(what, "line " + std::to_string(lineno) + ": '" + short_text(key) + "' given twice");
    fields[key] = {trim(line.substr(eq + 1)), lineno};
    if (key == "ElementDataFile") {  // always the last header line; the data may follow
      data_key = true;
      break;
    }
  }
  if (!data_key) fail(what, "no ElementDataFile line: not a MetaImage header, or a truncated one");
  const std::uint64_t header_end = consumed;
  auto get = [&](const std::string& k) -> const std::string* {
    const auto it = fields.find(k);
    return it == fields.end() ? nullptr : &it->second.first;
  };
  auto at = [&](const std::string& k) { return "line " + std::to_string(fields[k].second) + ": " + k; };
  auto is_true = [&](const std::string& k) {
    const std::string* v = get(k);
    if (!v) return false;
    if (*v == "True" || *v == "true" || *v == "1") return true;
    if (*v == "False" || *v == "false" || *v == "0") return false;
    fail(what, at(k) + ": '" + short_text(*v) + "' is not True or False");
  };

  if (const auto* o = get("ObjectType"); o && *o != "Image")
    fail(what, at("ObjectType") + ": '" + short_text(*o) + "'; only Image is supported");
  if (!get("NDims")) fail(what, "missing NDims");
  if (parse_int(what, at("NDims"), *get("NDims")) != 3)
    fail(what, at("NDims") + ": is " + short_text(*get("NDims")) + "; only 3-D images are supported");
  if (const auto* c = get("ElementNumberOfChannels"); c && parse_int(what, at("ElementNumberOfChannels"), *c) != 1)
    fail(what,
         at("ElementNumberOfChannels") + ": " + short_text(*c) + "; only scalar (1-channel) images are supported");
  if (!get("DimSize")) fail(what, "missing DimSize");
  const auto dim_toks = split_ws(*get("DimSize"));
  if (dim_toks.size() != 3) fail(what, at("DimSize") + ": expected 3 sizes, found " + std::to_string(dim_toks.size()));
  std::array<std::int64_t, 3> dims{};
  for (int a = 0; a < 3; ++a) dims[a] = parse_int(what, at("DimSize"), dim_toks[a]);

  std::array<double, 3> spacing{1, 1, 1};
  const char* sp_key = get("ElementSpacing") ? "ElementSpacing" : (get("ElementSize") ? "ElementSize" : nullptr);
  if (sp_key) {
    const auto t = split_ws(*get(sp_key));
    if (t.size() != 3) fail(what, at(sp_key) + ": expected 3 values, found " + std::to_string(t.size()));
    for (int a = 0; a < 3; ++a) {
      spacing[a] = parse_double(what, at(sp_key), t[a]);
      if (!(spacing[a] >= kMinSpacing && spacing[a] <= kMaxSpacing))
        fail(what, at(sp_key) + ": '" + short_text(t[a]) + "' must lie in 1e-12..1e12");
    }
  }
  for (const char* k : {"TransformMatrix", "Rotation", "Orientation"})
    if (const auto* m = get(k)) {
      const auto t = split_ws(*m);
      bool identity = t.size() == 9;
      for (std::size_t i = 0; identity && i < 9; ++i)
        identity = parse_double(what, at(k), t[i]) == (i % 4 == 0 ? 1.0 : 0.0);
      if (!identity)
        fail(what, at(k) + ": '" + short_text(*m) + "' is not the identity; only axis-aligned images are supported");
    }

  if (!get("ElementType")) fail(what, "missing ElementType");
  static const std::map<std::string, VoxelType> types = {{"MET_UCHAR", VoxelType::uint8},
                                                         {"MET_USHORT", VoxelType::uint16},
                                                         {"MET_SHORT", VoxelType::int16},
                                                         {"MET_FLOAT", VoxelType::float32}};
  const auto type_it = types.find(*get("ElementType"));
  if (type_it == types.end())
    fail(what, at("ElementType") + ": '" + short_text(*get("ElementType")) +
                   "' is not supported (valid: MET_UCHAR, MET_USHORT, MET_SHORT, MET_FLOAT)");
  const VoxelType type = type_it->second;
  const bool msb = is_true("ElementByteOrderMSB") || is_true("BinaryDataByteOrderMSB");
  if (const auto* b = get("BinaryData"); b && !is_true("BinaryData"))
    fail(what, at("BinaryData") + ": ASCII data is not supported");
  const bool compressed = is_true("CompressedData");

  const std::int64_t n = checked_sample_count(what + ": " + at("DimSize"), dims, options, voxel_bytes(type));
  const std::uint64_t expected = static_cast<std::uint64_t>(n) * voxel_bytes(type);
  const std::string& df = *get("ElementDataFile");
  fs::path data_path = path;
  std::string data_what = what;
  std::uint64_t offset = header_end, size = file_size;
  if (df != "LOCAL") {
    if (df == "LIST" || df.find(' ') != std::string::npos || df.find('%') != std::string::npos)
      fail(what, at("ElementDataFile") + ": '" + short_text(df) + "': multi-file data is not supported");
    data_path = fs::path(df).is_absolute() ? fs::path(df) : path.parent_path() / df;
    data_what = data_path.string() + " (data file of " + what + ")";
    size = file_size_or_fail(data_what, data_path);
    offset = 0;
  }
  if (const auto* h = get("HeaderSize")) {
    const std::int64_t hs = parse_int(what, at("HeaderSize"), *h);
    if (hs == -1 && !compressed) {
      if (size < offset + expected) check_exact_size(data_what, expected, size - std::min(size, offset));
      offset = size - expected;
    } else if (hs >= 0) {
      offset += static_cast<std::uint64_t>(hs);
    } else {
      fail(what, at("HeaderSize") + ": must be >= 0, or -1 for uncompressed data at the end of the file");
    }
  }
  if (offset > size) fail(data_what, "header size runs past the end of the file");
  std::uint64_t avail = size - offset;
  if (compressed) {
    if (const auto* cs = get("CompressedDataSize")) {
      const std::int64_t c = parse_int(what, at("CompressedDataSize"), *cs);
      if (c < 0 || static_cast<std::uint64_t>(c) > avail)
        fail(data_what, at("CompressedDataSize") + " " + std::to_string(c) + " but " + std::to_string(avail) +
                            " bytes follow the header");
      check_exact_size(data_what + " (compressed data)", static_cast<std::uint64_t>(c), avail);
    }
    const auto packed = read_file_range(data_what, data_path, offset, avail);
    const auto bytes = gunzip_exact(data_what, packed, expected);
    return decode_samples(what, bytes.data(), bytes.size(), dims, type, msb ? Endian::big : Endian::little, spacing,
                          options);
  }
  check_exact_size(data_what, expected, avail);
  const auto bytes = read_file_range(data_what, data_path, offset, expected);
  return decode_samples(what, bytes.data(), bytes.size(), dims, type, msb ? Endian::big : Endian::little, spacing,
                        options);
}

}  // namespace parz::sweep
