#include "cost_image.hpp"

#include <bit>
#include <cstdint>
#include <cstring>

#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"
#include "parz/base/text.hpp"
#include "parz/sweep/image.hpp"

namespace parz::app {
namespace fs = std::filesystem;

namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr std::size_t kMagicSize = 6;
// a header holds three short keys; NumPy pads it to 64 bytes, and never writes 64 KiB
constexpr std::uint32_t kMaxHeader = 1u << 16;
// as many pixels as simulate takes (analysis::kMaxCostImagePixels is 2048 x 2048), with room
constexpr std::uint64_t kMaxNpyBytes = std::uint64_t{1} << 30;

[[noreturn]] void fail(const fs::path& path, const std::string& what) { throw InputError(path.string() + ": " + what); }

std::string value_of(const std::string& header, const std::string& key, const fs::path& path) {
  const std::string quoted = "'" + key + "'";
  const auto k = header.find(quoted);
  if (k == std::string::npos) fail(path, "npy header has no '" + key + "' (header: " + short_text(header) + ")");
  auto colon = header.find(':', k + quoted.size());
  if (colon == std::string::npos) fail(path, "npy header: no value for '" + key + "'");
  std::size_t v = colon + 1;
  while (v < header.size() && header[v] == ' ') ++v;
  std::size_t e = v;
  if (v < header.size() && (header[v] == '\'' || header[v] == '"')) {
    e = header.find(header[v], v + 1);
    if (e == std::string::npos) fail(path, "npy header: unterminated string for '" + key + "'");
    return header.substr(v + 1, e - v - 1);
  }
  if (v < header.size() && header[v] == '(') {
    e = header.find(')', v);
    if (e == std::string::npos) fail(path, "npy header: unterminated shape");
    return header.substr(v, e - v + 1);
  }
  while (e < header.size() && header[e] != ',' && header[e] != '}') ++e;
  return header.substr(v, e - v);
}

std::vector<std::uint64_t> shape_of(const std::string& text, const fs::path& path) {
  std::vector<std::uint64_t> dims;
  std::size_t i = 1;  // after '('
  while (i < text.size()) {
    while (i < text.size() && (text[i] == ' ' || text[i] == ',')) ++i;
    if (i >= text.size() || text[i] == ')') break;
    std::uint64_t d = 0;
    std::size_t digits = 0;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9') {
      if (d > (std::uint64_t{1} << 40)) fail(path, "npy shape " + short_text(text) + ": a dimension is absurdly large");
      d = d * 10 + static_cast<std::uint64_t>(text[i] - '0');
      ++i, ++digits;
    }
    if (digits == 0) fail(path, "npy shape " + short_text(text) + " is not a tuple of integers");
    dims.push_back(d);
  }
  return dims;
}

}  // namespace

CostImage read_npy(const fs::path& path) {
  const std::string bytes = read_regular_file(path, "cost image (.npy)", kMaxNpyBytes);
  if (bytes.size() < kMagicSize + 4 || std::memcmp(bytes.data(), kMagic, kMagicSize) != 0)
    fail(path, "not a .npy file (no \\x93NUMPY magic)");
  const int major = static_cast<unsigned char>(bytes[6]);
  if (major < 1 || major > 3) fail(path, "npy version " + std::to_string(major) + " (this reader knows 1, 2 and 3)");
  std::size_t at = 8;
  std::uint32_t header_len = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[9]))
                                                            << 8;
    at = 10;
  } else {
    if (bytes.size() < 12) fail(path, "truncated npy header");
    for (int b = 0; b < 4; ++b)
      header_len |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[8 + b])) << (8 * b);
    at = 12;
  }
  if (header_len > kMaxHeader) fail(path, "npy header of " + std::to_string(header_len) + " bytes (at most 65536)");
  if (bytes.size() < at + header_len) fail(path, "truncated npy header: the file ends inside it");
  const std::string header = bytes.substr(at, header_len);
  at += header_len;
  const std::string descr = value_of(header, "descr", path);
  const std::string order = value_of(header, "fortran_order", path);
  const auto dims = shape_of(value_of(header, "shape", path), path);
  std::size_t item = 0;
  bool big = false;
  if (descr == "<f8" || descr == ">f8") item = 8;
  else if (descr == "<f4" || descr == ">f4") item = 4;
  else fail(path, "npy dtype '" + short_text(descr) + "': a cost image is float64 or float32 (<f8, >f8, <f4, >f4)");
  big = descr[0] == '>';
  if (order != "False" && order != "True")
    fail(path, "npy fortran_order '" + short_text(order) + "' is not True or False");
  if (dims.size() != 2)
    fail(path, "npy shape has " + std::to_string(dims.size()) + " dimensions; a cost image is (height, width)");
  if (dims[0] < 1 || dims[1] < 1 || dims[0] > 65536 || dims[1] > 65536)
    fail(path, "npy shape (" + std::to_string(dims[0]) + ", " + std::to_string(dims[1]) + ") is not 1..65536 a side");
  const std::uint64_t n = dims[0] * dims[1];
  if (bytes.size() - at != n * item)
    fail(path, "npy data of " + std::to_string(bytes.size() - at) + " bytes, expected " + std::to_string(n * item) +
                   " for shape (" + std::to_string(dims[0]) + ", " + std::to_string(dims[1]) + ") of " + descr);
  CostImage c;
  c.height = static_cast<int>(dims[0]);
  c.width = static_cast<int>(dims[1]);
  c.seconds.resize(n);
  const bool swap = big == (std::endian::native == std::endian::little);
  const bool fortran = order == "True";
  for (std::uint64_t i = 0; i < n; ++i) {
    unsigned char b[8];
    std::memcpy(b, bytes.data() + at + i * item, item);
    if (swap)
      for (std::size_t k = 0; k < item / 2; ++k) std::swap(b[k], b[item - 1 - k]);
    double v;
    if (item == 8) {
      std::memcpy(&v, b, 8);
    } else {
      float f;
      std::memcpy(&f, b, 4);
      v = f;
    }
    // element i is (row, column) = (i / width, i % width) in C order, (i % height, i / height) in Fortran's
    const std::uint64_t row = fortran ? i % dims[0] : i / dims[1], col = fortran ? i / dims[0] : i % dims[1];
    c.seconds[row * dims[1] + col] = v;
  }
  return c;
}

std::string npy_bytes(const CostImage& c) {
  std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (" + std::to_string(c.height) + ", " +
                       std::to_string(c.width) + "), }";
  // NumPy's layout: magic, version, length, header padded with spaces to a multiple of 64, '\n'
  const std::size_t total = kMagicSize + 4 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  std::string out(kMagic, kMagicSize);
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  out += header;
  const std::size_t at = out.size();
  out.resize(at + 8 * c.seconds.size());
  for (std::size_t i = 0; i < c.seconds.size(); ++i) {
    std::uint64_t bits = std::bit_cast<std::uint64_t>(c.seconds[i]);
    for (int b = 0; b < 8; ++b)
      out[at + 8 * i + static_cast<std::size_t>(b)] = static_cast<char>((bits >> (8 * b)) & 0xff);
  }
  return out;
}

CostImage read_cost_image(const fs::path& path) {
  if (path.extension() == ".npy") return read_npy(path);
  const sweep::Image img = sweep::read_image(path);
  CostImage c;
  c.width = img.width;
  c.height = img.height;
  c.seconds.resize(static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height));
  for (std::size_t i = 0; i < c.seconds.size(); ++i) c.seconds[i] = img.rgba[4 * i];  // the first channel
  return c;
}

StagedFile stage_cost_image(const CostImage& c, const fs::path& path) {
  if (path.extension() == ".npy") {
    StagedFile f(path);
    f.write(npy_bytes(c));
    f.close();
    return f;
  }
  sweep::Image img(c.width, c.height);  // seconds in R, G and B (float32), alpha 1
  for (std::size_t i = 0; i < c.seconds.size(); ++i) {
    const auto s = static_cast<float>(c.seconds[i]);
    img.rgba[4 * i] = img.rgba[4 * i + 1] = img.rgba[4 * i + 2] = s;
    img.rgba[4 * i + 3] = 1.0f;
  }
  return sweep::stage_image(img, path);
}

}  // namespace parz::app
