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

}  // namespace parz::test
