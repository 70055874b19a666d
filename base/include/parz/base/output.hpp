// Output files that are whole or absent. Every file a command writes is staged: its bytes go
// to a hidden temporary beside the final name, each write and the close are checked (a full
// disk or a file-size limit is an OutputError naming the path and the reason), and commit()
// renames it into place. A command with several outputs (an image and its run.json) commits
// them together only after all are written (commit_all). The temporaries are registered with
// the handlers install_cleanup_handlers() sets for SIGINT, SIGTERM and SIGHUP, which remove
// them before the process dies by the signal; commit_all blocks those signals between the
// renames. Only SIGKILL can leave a temporary behind.
#pragma once
#include <filesystem>
#include <string>
#include <utility>
#include <vector>
#include <initializer_list>
#include <string>
#include <string_view>

namespace parz {

class StagedFile {
 public:
  /// Creates the temporary `.NAME.tmpPID_N` (keeping NAME's extension) beside `path`.
  explicit StagedFile(std::filesystem::path path);
  ~StagedFile();  ///< removes the temporary unless committed
  StagedFile(StagedFile&& other) noexcept;
  StagedFile& operator=(StagedFile&&) = delete;
  StagedFile(const StagedFile&) = delete;
  StagedFile& operator=(const StagedFile&) = delete;

  /// Append bytes; OutputError with the system's reason on a short write.
  void write(std::string_view bytes);
  /// Flush and close, checked; then the file may be committed.
  void close();
  /// close() if needed, then rename into place.
  void commit();
  const std::filesystem::path& path() const { return path_; }

 private:
  void release();
  std::filesystem::path path_;
  std::string tmp_;  // registered with the signal handlers while the temporary exists
  int fd_ = -1;
  int slot_ = -1;
  bool committed_ = false;
};

/// Rename every file into place with SIGINT/SIGTERM/SIGHUP held back until the last one.
void commit_all(std::initializer_list<StagedFile*> files);
/// Write several whole files as one output: each through a staged temporary, with SIGINT,
/// SIGTERM and SIGHUP held back until the last is in place (a signal meanwhile ends the
/// process after it, with every file written), and on an error the ones already written
/// removed again. For a command's set of run.json files, so that an interrupted command
/// leaves all of them or none.
void write_files_together(const std::vector<std::pair<std::filesystem::path, std::string>>& files);
/// Write a whole file through a staged temporary (text, JSON, HTML).
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes);
/// Install the handlers that remove registered temporaries on SIGINT, SIGTERM and SIGHUP,
/// and ignore SIGXFSZ so that a file-size limit is a write error, not a silent death.
/// Handlers a command installs later (sweep's graceful stop) take precedence.
void install_cleanup_handlers();
/// Remove every registered temporary now (what the handlers do; async-signal-safe).
void remove_staged_temporaries() noexcept;

}  // namespace parz
