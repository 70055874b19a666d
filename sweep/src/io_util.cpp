#include "io_util.hpp"

#include <zlib.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"

namespace parz::sweep::io {
namespace fs = std::filesystem;

void fail(const std::string& what, const std::string& msg) { throw InputError(what + ": " + msg); }

std::string gfmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(b, e - b + 1));
}

std::vector<std::string> split_ws(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> out;
  for (std::string t; in >> t;) out.push_back(t);
  return out;
}

std::int64_t parse_int(const std::string& what, const std::string& field, const std::string& tok) {
  std::int64_t v = 0;
  const auto* end = tok.data() + tok.size();
  const auto [p, ec] = std::from_chars(tok.data(), end, v);
  if (ec == std::errc::result_out_of_range) fail(what, field + ": '" + short_text(tok) + "' is too large");
  if (ec != std::errc() || p != end) fail(what, field + ": '" + short_text(tok) + "' is not an integer");
  return v;
}

double parse_double(const std::string& what, const std::string& field, const std::string& tok) {
  // strtod accepts "nan"/"inf"; the callers reject non-finite values explicitly.
  char* end = nullptr;
  const double v = std::strtod(tok.c_str(), &end);
  if (tok.empty() || end != tok.c_str() + tok.size()) fail(what, field + ": '" + short_text(tok) + "' is not a number");
  return v;
}

std::vector<unsigned char> read_file_range(const std::string& what, const fs::path& path, std::uint64_t offset,
                                           std::uint64_t count) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(what, "cannot open '" + path.string() + "'");
  in.seekg(static_cast<std::streamoff>(offset));
  std::vector<unsigned char> buf(count);
  in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(count));
  if (static_cast<std::uint64_t>(in.gcount()) != count)
    fail(what, "read error: expected " + std::to_string(count) + " bytes at offset " + std::to_string(offset) +
                   ", got " + std::to_string(in.gcount()));
  return buf;
}

std::uint64_t file_size_or_fail(const std::string& what, const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(what, "file not found: '" + path.string() + "'");
  if (fs::is_directory(path, ec)) fail(what, "is a directory, not a volume file: '" + path.string() + "'");
  if (!fs::is_regular_file(path, ec))  // a device or FIFO: /dev/zero never ends, a FIFO blocks
    fail(what, "not a regular file (a device, FIFO or socket): '" + path.string() + "'");
  const auto size = fs::file_size(path, ec);
  if (ec) fail(what, "cannot read size of '" + path.string() + "': " + ec.message());
  return size;
}

void check_exact_size(const std::string& what, std::uint64_t expected, std::uint64_t found) {
  if (found < expected)
    fail(what, "truncated data: expected " + std::to_string(expected) + " bytes, found " + std::to_string(found));
  if (found > expected)
    fail(what, "trailing bytes: expected " + std::to_string(expected) + " bytes, found " + std::to_string(found) +
                   " (" + std::to_string(found - expected) + " extra)");
}

/// Inflate a gzip (or zlib) stream to exactly `expected` bytes. The output grows as data
/// arrives (a 100-byte header may declare gigabytes over a 20 KB stream), and what is wrong
/// is said precisely: a stream cut short, one without its trailer, or bytes after it.
std::vector<unsigned char> gunzip_exact(const std::string& what, const std::vector<unsigned char>& in,
                                        std::uint64_t expected) {
  std::vector<unsigned char> out;
  out.reserve(static_cast<std::size_t>(std::min<std::uint64_t>(expected, std::uint64_t{64} << 20)));
  z_stream zs{};
  if (inflateInit2(&zs, 15 + 32) != Z_OK) fail(what, "zlib initialisation failed");  // 32: auto gzip/zlib
  std::uint64_t consumed = 0;  // input bytes handed to zlib so far
  auto feed = [&] {
    const auto chunk = static_cast<uInt>(std::min<std::uint64_t>(in.size() - consumed, UINT32_MAX));
    zs.next_in = const_cast<Bytef*>(in.data() + consumed);
    zs.avail_in = chunk;
    consumed += chunk;
  };
  auto finish = [&](const std::string& msg) {
    inflateEnd(&zs);
    fail(what, msg);
  };
  feed();
  std::vector<unsigned char> chunk(1 << 16);
  bool ended = false;
  int members = 0;
  while (true) {
    zs.next_out = chunk.data();
    zs.avail_out = static_cast<uInt>(chunk.size());
    const int rc = inflate(&zs, Z_NO_FLUSH);
    const std::size_t got = chunk.size() - zs.avail_out;
    if (out.size() + got > expected)
      finish("trailing bytes: gzip data decompresses to more than the expected " + std::to_string(expected) + " bytes");
    out.insert(out.end(), chunk.begin(), chunk.begin() + static_cast<std::ptrdiff_t>(got));
    if (zs.avail_in == 0 && consumed < in.size()) feed();
    if (rc == Z_STREAM_END) {
      ++members;
      const std::uint64_t left = zs.avail_in + (in.size() - consumed);
      if (left == 0) {
        ended = true;
        break;
      }
      const std::uint64_t at = in.size() - left;
      // Another gzip member may follow (concatenated gzip files are valid); anything else is junk.
      if (left < 2 || in[at] != 0x1f || in[at + 1] != 0x8b) {
        finish(std::to_string(left) + " bytes of trailing junk after the compressed data (at offset " +
               std::to_string(at) + " of the data, after gzip member " + std::to_string(members) + ")");
      }
      inflateReset(&zs);
      continue;
    }
    if (rc == Z_BUF_ERROR && zs.avail_in == 0 && consumed == in.size()) break;  // input ran out
    if (rc != Z_OK && rc != Z_BUF_ERROR) {
      const std::string m = zs.msg ? zs.msg : "unknown error";
      finish("corrupt gzip data: " + m + " (after " + std::to_string(out.size()) + " decompressed bytes)");
    }
  }
  inflateEnd(&zs);
  if (!ended && out.size() == expected)
    fail(what, "gzip stream ends without its trailer (the last 8 bytes: CRC and length); the file was cut short");
  if (!ended || out.size() != expected)
    fail(what, "truncated data: expected " + std::to_string(expected) + " bytes after gzip decoding, found " +
                   std::to_string(out.size()) + (ended ? "" : " before the compressed stream was cut off"));
  return out;
}

}  // namespace parz::sweep::io
