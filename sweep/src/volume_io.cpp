// Volume readers: headerless raw and NRRD.
//
// Why the NRRD header parser is written here instead of using teem's libnrrd (Debian
// libteem-dev): teem allocates and reads the whole data block inside nrrdLoad before a
// caller can apply a memory limit, reports errors through its process-global biff stack
// (not reentrant, so not safe for loaders running on several threads), and does not notice
// trailing bytes in a detached raw file. The subset we accept is small and line-oriented
// (3-D, axis-aligned, raw or gzip), so a strict parser with line-numbered errors costs less
// than working around those. zlib does the gzip decoding.
#include "parz/sweep/volume_io.hpp"

#include "io_util.hpp"

#include <zlib.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <cctype>
#include <optional>
#include <string_view>
#include <sstream>

#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"
#include "parz/base/memory.hpp"

namespace parz::sweep {
namespace fs = std::filesystem;

namespace {
using namespace io;

// name_XxYxZ_type.raw, scanned by hand: std::regex's matcher recurses per character and
// overflows the stack on long names (a 60,000-character path).
struct RawName {
  std::array<std::string, 3> dims;
  std::string type;
};
std::optional<RawName> parse_raw_name(std::string_view name) {
  constexpr std::string_view ext = ".raw";
  if (name.size() < ext.size() || name.substr(name.size() - ext.size()) != ext) return std::nullopt;
  name.remove_suffix(ext.size());
  const auto us_type = name.rfind('_');
  if (us_type == std::string_view::npos) return std::nullopt;
  RawName r;
  r.type = std::string(name.substr(us_type + 1));
  if (r.type.empty()) return std::nullopt;
  for (char c : r.type)
    if (!std::isalnum(static_cast<unsigned char>(c))) return std::nullopt;
  const std::string_view head = name.substr(0, us_type);
  const auto us_dims = head.rfind('_');
  if (us_dims == std::string_view::npos) return std::nullopt;
  const std::string_view dims = head.substr(us_dims + 1);
  std::size_t pos = 0;
  for (int a = 0; a < 3; ++a) {
    const std::size_t end = a < 2 ? dims.find('x', pos) : dims.size();
    if (end == std::string_view::npos || end == pos) return std::nullopt;
    const std::string_view d = dims.substr(pos, end - pos);
    for (char c : d)
      if (c < '0' || c > '9') return std::nullopt;
    r.dims[a] = std::string(d);
    pos = end + 1;
  }
  return r;
}

// "(a,b,c) (d,e,f) (g,h,i)" of NRRD's space directions, scanned by hand (no recursive regex
// on a line of unbounded length).
std::vector<std::array<std::string, 3>> parse_vectors(std::string_view s, bool& ok) {
  std::vector<std::array<std::string, 3>> out;
  ok = true;
  std::size_t i = 0;
  auto skip_ws = [&] {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
  };
  while (true) {
    skip_ws();
    if (i == s.size()) break;
    if (s[i] != '(') {
      ok = false;
      return out;
    }
    ++i;
    std::array<std::string, 3> v;
    for (int c = 0; c < 3; ++c) {
      skip_ws();
      const std::size_t b = i;
      while (i < s.size() && s[i] != ',' && s[i] != ')' && s[i] != ' ' && s[i] != '\t' && s[i] != '(') ++i;
      v[c] = std::string(s.substr(b, i - b));
      skip_ws();
      const char want = c < 2 ? ',' : ')';
      if (v[c].empty() || i == s.size() || s[i] != want) {
        ok = false;
        return out;
      }
      ++i;
    }
    out.push_back(std::move(v));
  }
  return out;
}

}  // namespace

std::optional<VoxelType> parse_voxel_type(std::string_view name) {
  static const std::map<std::string, VoxelType, std::less<>> names = {
      {"uint8", VoxelType::uint8},           {"uchar", VoxelType::uint8},
      {"unsigned char", VoxelType::uint8},   {"uint8_t", VoxelType::uint8},
      {"uint16", VoxelType::uint16},         {"ushort", VoxelType::uint16},
      {"unsigned short", VoxelType::uint16}, {"unsigned short int", VoxelType::uint16},
      {"uint16_t", VoxelType::uint16},       {"int16", VoxelType::int16},
      {"short", VoxelType::int16},           {"short int", VoxelType::int16},
      {"signed short", VoxelType::int16},    {"signed short int", VoxelType::int16},
      {"int16_t", VoxelType::int16},         {"float32", VoxelType::float32},
      {"float", VoxelType::float32}};
  const auto it = names.find(name);
  if (it == names.end()) return std::nullopt;
  return it->second;
}

std::int64_t checked_sample_count(const std::string& what, std::array<std::int64_t, 3> dims, const LoadOptions& options,
                                  std::size_t file_voxel_bytes) {
  for (int a = 0; a < 3; ++a)
    if (dims[a] <= 0)
      fail(what, "dimension " + std::to_string(a) + " is " + std::to_string(dims[a]) +
                     "; every dimension must be at least 1");
  std::int64_t n = 0;
  std::int64_t bytes = 0;
  if (__builtin_mul_overflow(dims[0], dims[1], &n) || __builtin_mul_overflow(n, dims[2], &n) ||
      __builtin_mul_overflow(n, std::int64_t{sizeof(float)}, &bytes))
    fail(what, "dims " + std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]) +
                   " overflow a 64-bit sample count");
  if (static_cast<std::uint64_t>(bytes) > options.max_bytes)
    fail(what, "dims " + std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]) +
                   " need " + std::to_string(bytes) + " bytes, more than the memory limit of " +
                   std::to_string(options.max_bytes) + " bytes");
  // The file's bytes and the float samples are held at once while decoding.
  require_memory(
      static_cast<std::uint64_t>(bytes) + static_cast<std::uint64_t>(n) * file_voxel_bytes,
      what + ": dims " + std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]),
      "the samples");
  return n;
}

Volume decode_samples(const std::string& what, const unsigned char* data, std::size_t size,
                      std::array<std::int64_t, 3> dims, VoxelType type, Endian endian, std::array<double, 3> spacing,
                      const LoadOptions& options) {
  const std::int64_t n = checked_sample_count(what, dims, options);
  for (int a = 0; a < 3; ++a)
    if (!(spacing[a] >= kMinSpacing && spacing[a] <= kMaxSpacing))
      fail(what, "spacing " + std::to_string(a) + " is " + gfmt(spacing[a]) + "; spacings must lie in " +
                     gfmt(kMinSpacing) + ".." + gfmt(kMaxSpacing));
  const std::size_t vb = voxel_bytes(type);
  check_exact_size(what, static_cast<std::uint64_t>(n) * vb, size);

  Volume v;
  v.dims = dims;
  v.spacing = spacing;
  v.type = type;
  v.origin = what;
  v.samples.resize(static_cast<std::size_t>(n));
  const bool swap = endian == Endian::big;  // the host is little-endian (x86-64, aarch64)
  auto load = [&](std::size_t i, std::array<unsigned char, 4>& out) {
    const unsigned char* p = data + i * vb;
    for (std::size_t b = 0; b < vb && b < out.size(); ++b) out[b] = swap ? p[vb - 1 - b] : p[b];
  };
  for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) {
    std::array<unsigned char, 4> b{};
    load(i, b);
    float s = 0;
    switch (type) {
      case VoxelType::uint8: s = b[0]; break;
      case VoxelType::uint16: {
        std::uint16_t u;
        std::memcpy(&u, b.data(), 2);
        s = u;
        break;
      }
      case VoxelType::int16: {
        std::int16_t u;
        std::memcpy(&u, b.data(), 2);
        s = u;
        break;
      }
      case VoxelType::float32: std::memcpy(&s, b.data(), 4); break;
    }
    v.samples[i] = s;
  }
  v.update_statistics();
  if (v.non_finite_count > 0 && options.non_finite == NonFinitePolicy::reject) {
    const std::int64_t f = v.first_non_finite;
    const std::int64_t i = f % dims[0], j = (f / dims[0]) % dims[1], k = f / (dims[0] * dims[1]);
    fail(what, std::to_string(v.non_finite_count) + " non-finite samples (NaN/Inf), first at index " +
                   std::to_string(f) + " (i,j,k = " + std::to_string(i) + "," + std::to_string(j) + "," +
                   std::to_string(k) + "); reject is the default, choose transparent to render them as empty");
  }
  return v;
}

Volume read_raw(const fs::path& path, const RawLayout& layout, const LoadOptions& options) {
  const std::string what = path.string();
  std::array<std::int64_t, 3> dims{};
  VoxelType type{};
  const std::string name = path.filename().string();
  const auto named = parse_raw_name(name);
  if (layout.dims) {
    dims = *layout.dims;
  } else if (named) {
    for (int a = 0; a < 3; ++a) dims[a] = parse_int(what, "dimension in file name", named->dims[a]);
  } else {
    fail(what,
         "a raw file's name must read name_XxYxZ_type.raw (e.g. head_256x256x113_uint16.raw); "
         "rename it, give volume.dims and volume.type in the scene, or write a .nhdr header");
  }
  if (layout.type) {
    type = *layout.type;
  } else if (named) {
    const auto t = parse_voxel_type(named->type);
    if (!t)
      fail(what,
           "unknown voxel type '" + short_text(named->type) + "' in file name (valid: uint8, uint16, int16, float32)");
    type = *t;
  } else {
    fail(what, "no voxel type: the file name has none; give volume.type in the scene (uint8, uint16, int16, float32)");
  }
  const std::int64_t n = checked_sample_count(what, dims, options, voxel_bytes(type));
  const std::uint64_t file_size = file_size_or_fail(what, path);
  if (layout.byte_offset > file_size)
    fail(what, "byte offset " + std::to_string(layout.byte_offset) + " is past the end of the file (" +
                   std::to_string(file_size) + " bytes)");
  const std::uint64_t size = file_size - layout.byte_offset;
  check_exact_size(what, static_cast<std::uint64_t>(n) * voxel_bytes(type), size);
  const auto bytes = read_file_range(what, path, layout.byte_offset, size);
  return decode_samples(what, bytes.data(), bytes.size(), dims, type, layout.endian, layout.spacing, options);
}

Volume read_nrrd(const fs::path& path, const LoadOptions& options) {
  const std::string what = path.string();
  const std::uint64_t file_size = file_size_or_fail(what, path);
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(what, "cannot open file");

  constexpr std::uint64_t kMaxHeader = 1 << 20;
  std::string line;
  std::uint64_t consumed = 0;
  auto next_line = [&](std::string& out) -> bool {
    if (!std::getline(in, out)) return false;
    consumed += out.size() + (in.eof() ? 0 : 1);
    if (consumed > kMaxHeader) fail(what, "header longer than 1 MiB without an end; is this a NRRD file?");
    if (!out.empty() && out.back() == '\r') out.pop_back();
    return true;
  };
  if (!next_line(line) || line.rfind("NRRD000", 0) != 0 || line.size() != 8 || line[7] < '1' || line[7] > '5')
    fail(what, "not a NRRD file: the first line must be the magic NRRD0001..NRRD0005");

  std::map<std::string, std::pair<std::string, int>> fields;  // field -> (value, line number)
  static const std::map<std::string, std::string> canonical = {{"type", "type"},
                                                               {"dimension", "dimension"},
                                                               {"sizes", "sizes"},
                                                               {"spacings", "spacings"},
                                                               {"space directions", "space directions"},
                                                               {"space origin", "space origin"},
                                                               {"space", "space"},
                                                               {"space dimension", "space dimension"},
                                                               {"encoding", "encoding"},
                                                               {"endian", "endian"},
                                                               {"data file", "data file"},
                                                               {"datafile", "data file"},
                                                               {"byte skip", "byte skip"},
                                                               {"byteskip", "byte skip"},
                                                               {"line skip", "line skip"},
                                                               {"lineskip", "line skip"},
                                                               {"content", "content"},
                                                               {"kinds", "kinds"},
                                                               {"centers", "centers"},
                                                               {"centerings", "centers"},
                                                               {"units", "units"},
                                                               {"space units", "space units"},
                                                               {"labels", "labels"},
                                                               {"min", "min"},
                                                               {"max", "max"},
                                                               {"old min", "old min"},
                                                               {"oldmin", "old min"},
                                                               {"old max", "old max"},
                                                               {"oldmax", "old max"},
                                                               {"measurement frame", "measurement frame"},
                                                               {"thicknesses", "thicknesses"},
                                                               {"axis mins", "axis mins"},
                                                               {"axismins", "axis mins"},
                                                               {"axis maxs", "axis maxs"},
                                                               {"axismaxs", "axis maxs"},
                                                               {"sample units", "sample units"},
                                                               {"sampleunits", "sample units"}};
  int lineno = 1;
  bool blank_seen = false;
  while (next_line(line)) {
    ++lineno;
    if (line.empty()) {
      blank_seen = true;
      break;
    }
    if (line[0] == '#') continue;
    if (line.find(":=") != std::string::npos) continue;  // key/value pair: free-form, ignored
    const auto colon = line.find(": ");
    if (colon == std::string::npos)
      fail(what, "line " + std::to_string(lineno) + ": malformed header line '" + short_text(line) +
                     "' (expected 'field: value')");
    const std::string key = line.substr(0, colon);
    const auto c = canonical.find(key);
    if (c == canonical.end())
      fail(what, "line " + std::to_string(lineno) + ": unknown NRRD field '" + short_text(key) + "'");
    if (fields.count(c->second))
      fail(what, "line " + std::to_string(lineno) + ": field '" + short_text(key) + "' given twice");
    fields[c->second] = {trim(line.substr(colon + 2)), lineno};
    // "data file: LIST" is followed by one file name per line up to the end of the file:
    // say so here, not "malformed header line" at the first name.
    if (c->second == "data file") {
      const std::string& df = fields[c->second].first;
      if (df == "LIST" || df.rfind("LIST ", 0) == 0)
        fail(what,
             "line " + std::to_string(lineno) +
                 ": 'data file: LIST' (one slice file per line) is not supported; join the slices into one raw file");
    }
  }
  const std::uint64_t header_end = consumed;
  auto field = [&](const std::string& k) -> const std::string* {
    const auto it = fields.find(k);
    return it == fields.end() ? nullptr : &it->second.first;
  };
  auto at = [&](const std::string& k) { return "line " + std::to_string(fields[k].second) + ": " + k; };
  for (const char* req : {"type", "dimension", "sizes", "encoding"})
    if (!field(req)) fail(what, std::string("missing required field '") + req + "'");

  const auto type = parse_voxel_type(*field("type"));
  if (!type)
    fail(what, at("type") + ": unknown or unsupported type '" + *field("type") +
                   "' (valid: uint8/uchar, uint16/ushort, int16/short, float)");
  if (parse_int(what, at("dimension"), *field("dimension")) != 3)
    fail(what, at("dimension") + ": is " + *field("dimension") + "; only 3-D volumes are supported");
  const auto size_toks = split_ws(*field("sizes"));
  if (size_toks.size() != 3) fail(what, at("sizes") + ": expected 3 sizes, found " + std::to_string(size_toks.size()));
  std::array<std::int64_t, 3> dims{};
  for (int a = 0; a < 3; ++a) dims[a] = parse_int(what, at("sizes"), size_toks[a]);

  std::array<double, 3> spacing{1.0, 1.0, 1.0};
  if (field("spacings") && field("space directions"))
    fail(what, "both 'spacings' and 'space directions' given; NRRD allows one");
  if (const auto* s = field("spacings")) {
    const auto toks = split_ws(*s);
    if (toks.size() != 3) fail(what, at("spacings") + ": expected 3 values, found " + std::to_string(toks.size()));
    for (int a = 0; a < 3; ++a) {
      spacing[a] = parse_double(what, at("spacings"), toks[a]);
      if (!(spacing[a] >= kMinSpacing && spacing[a] <= kMaxSpacing))
        fail(what, at("spacings") + ": '" + short_text(toks[a]) + "' must lie in " + gfmt(kMinSpacing) + ".." +
                       gfmt(kMaxSpacing));
    }
  }
  if (const auto* s = field("space directions")) {
    bool ok = true;
    std::vector<std::array<double, 3>> dirs;
    for (const auto& v : parse_vectors(*s, ok))
      dirs.push_back({parse_double(what, at("space directions"), v[0]),
                      parse_double(what, at("space directions"), v[1]),
                      parse_double(what, at("space directions"), v[2])});
    if (!ok) dirs.clear();
    if (dirs.size() != 3)
      fail(what, at("space directions") + ": expected three 3-vectors like (1,0,0), got '" + short_text(*s) + "'");
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        const double d = dirs[a][b];
        if (a == b && std::isfinite(d) && d > 0 && !(d >= kMinSpacing && d <= kMaxSpacing))
          fail(what, at("space directions") + ": step " + gfmt(d) + " of axis " + std::to_string(a) + " must lie in " +
                         gfmt(kMinSpacing) + ".." + gfmt(kMaxSpacing));
        if ((a == b && !(std::isfinite(d) && d > 0)) || (a != b && d != 0))
          fail(what, at("space directions") + ": '" + short_text(*s) +
                         "' is not axis-aligned with positive steps; only diagonal space directions are supported");
      }
    for (int a = 0; a < 3; ++a) spacing[a] = dirs[a][a];
  }

  const std::string enc = *field("encoding");
  const bool gzip = enc == "gzip" || enc == "gz";
  if (!gzip && enc != "raw")
    fail(what, at("encoding") + ": unsupported encoding '" + short_text(enc) + "' (valid: raw, gzip)");
  Endian endian = Endian::little;
  if (const auto* e = field("endian")) {
    if (*e == "big") endian = Endian::big;
    else if (*e != "little") fail(what, at("endian") + ": '" + short_text(*e) + "' (valid: little, big)");
  } else if (voxel_bytes(*type) > 1) {
    fail(what, "missing field 'endian' (required for multi-byte types)");
  }
  std::int64_t byte_skip = 0, line_skip = 0;
  if (const auto* b = field("byte skip")) byte_skip = parse_int(what, at("byte skip"), *b);
  if (const auto* l = field("line skip")) line_skip = parse_int(what, at("line skip"), *l);
  if (line_skip < 0) fail(what, at("line skip") + ": must be >= 0");
  if (byte_skip < -1) fail(what, at("byte skip") + ": must be >= -1");
  if (byte_skip == -1 && gzip) fail(what, at("byte skip") + ": -1 is only valid with raw encoding");

  const std::int64_t n = checked_sample_count(what + ": " + at("sizes"), dims, options, voxel_bytes(*type));
  const std::uint64_t expected = static_cast<std::uint64_t>(n) * voxel_bytes(*type);

  fs::path data_path = path;
  std::uint64_t data_offset = header_end;
  std::uint64_t data_size = file_size;
  std::string data_what = what;
  if (const auto* df = field("data file")) {
    if (*df == "LIST" || df->find(' ') != std::string::npos || df->find('%') != std::string::npos)
      fail(what, at("data file") + ": multi-file data ('" + short_text(*df) + "') is not supported");
    data_path = fs::path(*df).is_absolute() ? fs::path(*df) : path.parent_path() / *df;
    data_what = data_path.string() + " (data file of " + what + ")";
    data_size = file_size_or_fail(data_what, data_path);
    data_offset = 0;
  } else if (!blank_seen) {
    fail(what, "no 'data file' field and no blank line before attached data: the header has no data");
  }
  if (line_skip > 0) {
    std::ifstream d(data_path, std::ios::binary);
    d.seekg(static_cast<std::streamoff>(data_offset));
    std::string skipped;
    for (std::int64_t l = 0; l < line_skip; ++l) {
      if (!std::getline(d, skipped))
        fail(data_what, "line skip " + std::to_string(line_skip) + " runs past the end of the file");
      data_offset += skipped.size() + 1;
    }
  }
  if (byte_skip == -1) {
    if (data_size < data_offset + expected)
      check_exact_size(data_what, expected, data_size - std::min(data_size, data_offset));
    data_offset = data_size - expected;
  } else {
    data_offset += static_cast<std::uint64_t>(byte_skip);
  }
  if (data_offset > data_size) fail(data_what, "byte skip runs past the end of the file");
  const std::uint64_t avail = data_size - data_offset;
  if (!gzip) {
    check_exact_size(data_what, expected, avail);
    const auto bytes = read_file_range(data_what, data_path, data_offset, expected);
    Volume v = decode_samples(what, bytes.data(), bytes.size(), dims, *type, endian, spacing, options);
    return v;
  }
  const auto packed = read_file_range(data_what, data_path, data_offset, avail);
  const auto bytes = gunzip_exact(data_what, packed, expected);
  return decode_samples(what, bytes.data(), bytes.size(), dims, *type, endian, spacing, options);
}

Volume read_volume(const fs::path& path, const LoadOptions& options) {
  file_size_or_fail(path.string(), path);  // what the path is, before any format's advice on its name
  const auto ext = path.extension().string();
  if (ext == ".nrrd" || ext == ".nhdr") return read_nrrd(path, options);
  if (ext == ".mhd" || ext == ".mha") return read_metaimage(path, options);
  if (ext == ".vti") return read_vti(path, options);
  if (ext == ".nii" || ext == ".hdr" || (ext == ".gz" && path.stem().extension() == ".nii"))
    return read_nifti(path, options);
  return read_raw(path, {}, options);
}

}  // namespace parz::sweep
