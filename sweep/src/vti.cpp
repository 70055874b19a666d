// VTK XML ImageData (.vti) through pugixml: one piece, the point data's scalars (the array
// PointData's Scalars attribute names, else the first), as ascii, inline base64 "binary" or
// appended (raw or base64) data, optionally compressed by vtkZLibDataCompressor.
//
// Appended raw data is binary after the AppendedData element's '_' and is not XML, so the
// XML parser sees the file only up to there (VTK's own readers do the same).
#include <pugixml.hpp>

#include <cmath>
#include <cstring>
#include <map>
#include <sstream>

#include "io_util.hpp"
#include "parz/base/json_input.hpp"
#include "parz/sweep/volume_io.hpp"

namespace parz::sweep {
namespace fs = std::filesystem;
using namespace io;

namespace {

// Base64, quartet by quartet: VTK encodes a compressed array's header and its blocks as
// separate base64 runs, so '=' padding may occur mid-stream.
std::vector<unsigned char> base64_decode(const std::string& what, std::string_view s) {
  auto val = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::vector<unsigned char> out;
  out.reserve(s.size() / 4 * 3);
  char q[4];
  int k = 0;
  for (char c : s) {
    if (c == ' ' || c == '\n' || c == '\r' || c == '\t') continue;
    if (c != '=' && val(c) < 0)
      fail(what, std::string("invalid base64 character '") + short_text(std::string(1, c)) + "'");
    q[k++] = c;
    if (k < 4) continue;
    k = 0;
    if (q[0] == '=' || q[1] == '=') fail(what, "malformed base64 padding");
    const int a = val(q[0]), b = val(q[1]);
    out.push_back(static_cast<unsigned char>(a << 2 | b >> 4));
    if (q[2] == '=') continue;
    const int c2 = val(q[2]);
    out.push_back(static_cast<unsigned char>((b & 15) << 4 | c2 >> 2));
    if (q[3] == '=') continue;
    out.push_back(static_cast<unsigned char>((c2 & 3) << 6 | val(q[3])));
  }
  if (k != 0) fail(what, "base64 data ends mid-quartet (truncated?)");
  return out;
}

struct Reader {
  std::string what;
  bool big = false;
  bool uint64_headers = false;
  bool compressed = false;

  std::uint64_t read_uint(const unsigned char* p) const {
    std::uint64_t v = 0;
    const int n = uint64_headers ? 8 : 4;
    for (int i = 0; i < n; ++i) v |= std::uint64_t{p[big ? n - 1 - i : i]} << (8 * i);
    return v;
  }

  // One array's bytes from a binary stream starting at `data` (`size` bytes available):
  // [n] + data, or when compressed [blocks, block size, last size, compressed sizes...] + blocks.
  // Returns the bytes consumed through `used`.
  std::vector<unsigned char> unpack(const unsigned char* data, std::size_t size, std::uint64_t expected,
                                    std::size_t& used) const {
    const std::size_t h = uint64_headers ? 8 : 4;
    if (!compressed) {
      if (size < h) fail(what, "binary array shorter than its header");
      const std::uint64_t n = read_uint(data);
      if (n != expected)
        fail(what, "the array holds " + std::to_string(n) + " bytes; the extent needs " + std::to_string(expected));
      if (size - h < n) check_exact_size(what, n, size - h);
      used = h + n;
      return std::vector<unsigned char>(data + h, data + h + n);
    }
    if (size < 3 * h) fail(what, "compressed array shorter than its header");
    const std::uint64_t blocks = read_uint(data), block = read_uint(data + h), last = read_uint(data + 2 * h);
    if (blocks > (size - 3 * h) / h)
      fail(what, "compressed array header declares " + std::to_string(blocks) + " blocks");
    // Each size bounded by what the extent needs before any product: a header whose sizes
    // wrap past 2^64 would otherwise pass and let one block inflate without limit.
    if (blocks > 0 && (block == 0 || last > block))
      fail(what, "compressed array header: block size " + std::to_string(block) + ", last block " +
                     std::to_string(last) + " (a block holds at least a byte, the last at most a block)");
    if (blocks > 1 && (block > expected || blocks - 1 > expected / block))
      fail(what, "compressed array header: " + std::to_string(blocks) + " blocks of " + std::to_string(block) +
                     " bytes exceed the " + std::to_string(expected) + " bytes the extent needs");
    const std::uint64_t total = blocks == 0 ? 0 : (blocks - 1) * block + (last == 0 ? block : last);
    if (total != expected)
      fail(what, "compressed array decompresses to " + std::to_string(total) + " bytes; the extent needs " +
                     std::to_string(expected));
    std::size_t pos = 3 * h + blocks * h;
    std::vector<unsigned char> out;
    out.reserve(expected);
    for (std::uint64_t b = 0; b < blocks; ++b) {
      const std::uint64_t cs = read_uint(data + 3 * h + b * h);
      if (cs > size - pos) fail(what, "compressed block " + std::to_string(b) + " runs past the end of the data");
      const std::uint64_t raw = b + 1 == blocks && last != 0 ? last : block;
      const auto part = gunzip_exact(what + " (block " + std::to_string(b) + ")",
                                     std::vector<unsigned char>(data + pos, data + pos + cs), raw);
      out.insert(out.end(), part.begin(), part.end());
      pos += cs;
    }
    used = pos;
    return out;
  }
};

}  // namespace

Volume read_vti(const fs::path& path, const LoadOptions& options) {
  const std::string what = path.string();
  const std::uint64_t size = file_size_or_fail(what, path);
  std::string text;
  {
    const auto bytes = read_file_range(what, path, 0, size);
    text.assign(bytes.begin(), bytes.end());
  }
  // Cut the binary appended section off before XML parsing.
  std::size_t appended_at = std::string::npos;
  std::string xml = text;
  if (const auto ad = text.find("<AppendedData"); ad != std::string::npos) {
    const auto gt = text.find('>', ad);
    const auto us = gt == std::string::npos ? std::string::npos : text.find('_', gt);
    if (us == std::string::npos) fail(what, "AppendedData without its '_' marker");
    appended_at = us + 1;
    xml = text.substr(0, gt + 1) + "</AppendedData></VTKFile>";
  }
  pugi::xml_document doc;
  const auto parsed = doc.load_buffer(xml.data(), xml.size());
  if (!parsed)
    fail(what, std::string("malformed XML at byte ") + std::to_string(parsed.offset) + ": " + parsed.description());
  const auto file = doc.child("VTKFile");
  if (!file) fail(what, "no VTKFile element: not a VTK XML file");
  if (std::string(file.attribute("type").as_string()) != "ImageData")
    fail(what,
         "VTKFile type '" + short_text(file.attribute("type").as_string()) + "'; only ImageData (.vti) is supported");
  Reader r;
  r.what = what;
  const std::string order = file.attribute("byte_order").as_string("LittleEndian");
  if (order != "LittleEndian" && order != "BigEndian")
    fail(what, "byte_order '" + short_text(order) + "' (valid: LittleEndian, BigEndian)");
  r.big = order == "BigEndian";
  const std::string header_type = file.attribute("header_type").as_string("UInt32");
  if (header_type != "UInt32" && header_type != "UInt64")
    fail(what, "header_type '" + short_text(header_type) + "' (valid: UInt32, UInt64)");
  r.uint64_headers = header_type == "UInt64";
  if (const auto c = file.attribute("compressor")) {
    if (std::string(c.as_string()) != "vtkZLibDataCompressor")
      fail(what, "compressor '" + short_text(c.as_string()) + "' is not supported (valid: vtkZLibDataCompressor)");
    r.compressed = true;
  }
  const auto image = file.child("ImageData");
  if (!image) fail(what, "no ImageData element");
  std::array<std::int64_t, 6> ext{};
  {
    std::istringstream in(image.attribute("WholeExtent").as_string());
    for (auto& e : ext)
      if (!(in >> e)) fail(what, "ImageData WholeExtent: expected 6 integers");
    std::string rest;
    if (in >> rest) fail(what, "ImageData WholeExtent: more than 6 integers ('" + short_text(rest) + "')");
    for (auto e : ext)  // VTK's extents are ints: this also keeps hi - lo + 1 from overflowing
      if (e < -(std::int64_t{1} << 31) || e >= (std::int64_t{1} << 31))
        fail(what, "ImageData WholeExtent: " + std::to_string(e) + " is outside a 32-bit integer");
  }
  std::array<std::int64_t, 3> dims{};
  for (int a = 0; a < 3; ++a) {
    dims[a] = ext[2 * a + 1] - ext[2 * a] + 1;
    if (dims[a] < 1) fail(what, "ImageData WholeExtent: axis " + std::to_string(a) + " is empty");
  }
  std::array<double, 3> spacing{1, 1, 1};
  if (const auto sp = image.attribute("Spacing")) {
    std::istringstream in(sp.as_string());
    for (auto& s : spacing)
      if (!(in >> s)) fail(what, "ImageData Spacing: expected 3 numbers");
    for (int a = 0; a < 3; ++a) {
      spacing[a] = std::abs(spacing[a]);
      if (!(spacing[a] >= kMinSpacing && spacing[a] <= kMaxSpacing))
        fail(what, "ImageData Spacing: " + gfmt(spacing[a]) + " must lie in 1e-12..1e12");
    }
  }
  if (const auto dir = image.attribute("Direction")) {
    std::istringstream in(dir.as_string());
    for (int i = 0; i < 9; ++i) {
      double d = 0;
      if (!(in >> d) || std::abs(d) != (i % 4 == 0 ? 1.0 : 0.0))
        fail(what, "ImageData Direction '" + short_text(dir.as_string()) + "': only axis-aligned images are supported");
    }
  }
  const auto pieces = std::distance(image.children("Piece").begin(), image.children("Piece").end());
  if (pieces != 1) fail(what, std::to_string(pieces) + " pieces; only single-piece files are supported");
  const auto pd = image.child("Piece").child("PointData");
  if (!pd) fail(what, "no PointData (cell data is not supported: samples must sit on the grid points)");
  pugi::xml_node array;
  const std::string scalars = pd.attribute("Scalars").as_string();
  for (auto a : pd.children("DataArray"))
    if (scalars.empty() || scalars == a.attribute("Name").as_string()) {
      array = a;
      break;
    }
  if (!array)
    fail(what,
         "no DataArray" + (scalars.empty() ? std::string() : " named '" + short_text(scalars) + "'") + " in PointData");
  const std::string aname = std::string("DataArray '") + short_text(array.attribute("Name").as_string()) + "'";
  if (array.attribute("NumberOfComponents").as_int(1) != 1)
    fail(what, aname + ": only 1-component (scalar) arrays are supported");
  static const std::map<std::string, VoxelType> types = {{"UInt8", VoxelType::uint8},
                                                         {"UInt16", VoxelType::uint16},
                                                         {"Int16", VoxelType::int16},
                                                         {"Float32", VoxelType::float32}};
  const auto t = types.find(array.attribute("type").as_string());
  if (t == types.end())
    fail(what, aname + ": type '" + short_text(array.attribute("type").as_string()) +
                   "' is not supported (valid: UInt8, UInt16, Int16, Float32)");
  const VoxelType type = t->second;
  const std::int64_t n = checked_sample_count(what + ": WholeExtent", dims, options, 2 * voxel_bytes(type));
  const std::uint64_t expected = static_cast<std::uint64_t>(n) * voxel_bytes(type);
  const std::string format = array.attribute("format").as_string("ascii");
  const std::string awhat = what + ": " + aname;
  std::vector<unsigned char> bytes;
  const Endian endian = r.big ? Endian::big : Endian::little;
  if (format == "ascii") {
    std::istringstream in(array.child_value());
    std::vector<float> vals;
    vals.reserve(static_cast<std::size_t>(n));
    for (double d; in >> d;) vals.push_back(static_cast<float>(d));
    if (!in.eof()) fail(awhat, "non-numeric text in ascii data after " + std::to_string(vals.size()) + " values");
    check_exact_size(awhat + " (values)", static_cast<std::uint64_t>(n), vals.size());
    bytes.resize(vals.size() * 4);
    std::memcpy(bytes.data(), vals.data(), bytes.size());
    return decode_samples(what, bytes.data(), bytes.size(), dims, VoxelType::float32, Endian::little, spacing, options);
  }
  std::size_t used = 0;
  if (format == "binary") {
    const auto raw = base64_decode(awhat, array.child_value());
    bytes = r.unpack(raw.data(), raw.size(), expected, used);
    if (used != raw.size())
      fail(awhat, std::to_string(raw.size() - used) + " bytes of inline data after the array's " +
                      std::to_string(used) + " (trailing data)");
  } else if (format == "appended") {
    if (appended_at == std::string::npos) fail(awhat, "format appended but the file has no AppendedData");
    const auto ad = file.child("AppendedData");
    const std::string enc = ad.attribute("encoding").as_string("raw");
    if (!array.attribute("offset")) fail(awhat, "appended data without an offset");
    const std::int64_t off = parse_int(awhat, "offset", trim(array.attribute("offset").as_string()));
    if (off < 0) fail(awhat, "offset " + std::to_string(off) + " is negative");
    if (enc == "raw") {
      if (appended_at + static_cast<std::uint64_t>(off) > text.size())
        fail(awhat, "offset runs past the end of the file");
      const auto* p = reinterpret_cast<const unsigned char*>(text.data()) + appended_at + off;
      bytes = r.unpack(p, text.size() - appended_at - static_cast<std::size_t>(off), expected, used);
    } else if (enc == "base64") {
      const auto end = text.find('<', appended_at);
      const std::string_view b64 =
          std::string_view(text).substr(appended_at, end == std::string::npos ? std::string::npos : end - appended_at);
      if (static_cast<std::uint64_t>(off) > b64.size()) fail(awhat, "offset runs past the appended data");
      const auto raw = base64_decode(awhat, b64.substr(static_cast<std::size_t>(off)));
      bytes = r.unpack(raw.data(), raw.size(), expected, used);
    } else {
      fail(awhat, "AppendedData encoding '" + short_text(enc) + "' (valid: raw, base64)");
    }
  } else {
    fail(awhat, "format '" + short_text(format) + "' (valid: ascii, binary, appended)");
  }
  return decode_samples(what, bytes.data(), bytes.size(), dims, type, endian, spacing, options);
}

}  // namespace parz::sweep
