// Helpers the volume readers share (internal to parz::sweep, not installed): errors that
// name the source, strict number parsing, bounded file reads, exact-size checks, gzip/zlib
// inflation that grows as data arrives.
#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace parz::sweep::io {

/// throw InputError(what + ": " + msg)
[[noreturn]] void fail(const std::string& what, const std::string& msg);
std::string gfmt(double v);  ///< %g
std::string trim(std::string_view s);
std::vector<std::string> split_ws(const std::string& s);
std::int64_t parse_int(const std::string& what, const std::string& field, const std::string& tok);
/// strtod of the whole token (nan/inf accepted: callers reject non-finite values)
double parse_double(const std::string& what, const std::string& field, const std::string& tok);
std::vector<unsigned char> read_file_range(const std::string& what, const std::filesystem::path& path,
                                           std::uint64_t offset, std::uint64_t count);
std::uint64_t file_size_or_fail(const std::string& what, const std::filesystem::path& path);
void check_exact_size(const std::string& what, std::uint64_t expected, std::uint64_t found);
/// Inflate gzip or zlib data to exactly `expected` bytes (InputError saying what is wrong).
std::vector<unsigned char> gunzip_exact(const std::string& what, const std::vector<unsigned char>& in,
                                        std::uint64_t expected);

}  // namespace parz::sweep::io
