// Test helpers: where ../shared/data lives, a SHA-256 for checking sample bytes, scratch
// directories, and file writers for hand-made bad inputs. Test-only code.
#pragma once
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace parz::test {

/// ../shared/data if it exists (overridable with PARZ_DATA_DIR), else nullopt.
std::optional<std::filesystem::path> data_dir();
/// Print the standard skip line; ctest reports the test as skipped (SKIP_REGULAR_EXPRESSION).
void skip(const std::string& why);

std::string sha256_hex(const unsigned char* data, std::size_t size);

/// A fresh directory under the system temp dir, removed when the object dies.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& tag);
  ~ScratchDir();
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

void write_bytes(const std::filesystem::path& p, const std::vector<unsigned char>& bytes);
void write_text(const std::filesystem::path& p, const std::string& text);
std::vector<unsigned char> gzip(const std::vector<unsigned char>& bytes);
std::string read_text(const std::filesystem::path& p);

/// A finished program run: exit code (-1 when killed by a signal), stdout and stderr.
struct Run {
  int code;
  std::string out, err;
};
/// Run `exe args` through /bin/sh (args are shell words; `prefix` goes before, e.g.
/// "ulimit -f 8;"), capturing both streams in files under `dir` that are removed again.
Run run_program(const std::string& exe, const std::string& args, const std::filesystem::path& dir,
                const std::string& prefix = "");

}  // namespace parz::test
