#include "parz/base/output.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>

#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"

namespace parz {
namespace fs = std::filesystem;

namespace {

// Temporaries in flight, for the signal handlers: a fixed table of C strings (no allocation
// and no locks in a handler). A command has a handful of outputs open at a time.
constexpr int kSlots = 64;
std::array<std::atomic<const char*>, kSlots> g_temporaries{};

int register_temporary(const char* path) {
  for (int i = 0; i < kSlots; ++i) {
    const char* expected = nullptr;
    if (g_temporaries[i].compare_exchange_strong(expected, path)) return i;
  }
  return -1;  // table full: the file is still removed on errors, just not on a signal
}

void unregister(int slot) {
  if (slot >= 0) g_temporaries[slot].store(nullptr);
}

extern "C" void on_termination_signal(int sig) {
  remove_staged_temporaries();
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

std::string reason(int err) { return std::strerror(err); }

/// SIGINT, SIGTERM and SIGHUP held back for the scope (a signal meanwhile is delivered at
/// its end), so that a set of files lands whole.
class HeldSignals {
 public:
  HeldSignals() {
    sigset_t block;
    sigemptyset(&block);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&block, sig);
    pthread_sigmask(SIG_BLOCK, &block, &old_);
  }
  ~HeldSignals() { pthread_sigmask(SIG_SETMASK, &old_, nullptr); }
  HeldSignals(const HeldSignals&) = delete;
  HeldSignals& operator=(const HeldSignals&) = delete;

 private:
  sigset_t old_;
};

}  // namespace

void remove_staged_temporaries() noexcept {
  for (auto& slot : g_temporaries)
    if (const char* p = slot.load()) ::unlink(p);
}

void install_cleanup_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_termination_signal;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::sigaction(sig, &sa, nullptr);
  ::signal(SIGXFSZ, SIG_IGN);
}

StagedFile::StagedFile(fs::path path) : path_(std::move(path)) {
  static std::atomic<unsigned> counter{0};
  const fs::path dir = path_.parent_path();
  tmp_ = (dir / ("." + path_.stem().string() + ".tmp" + std::to_string(::getpid()) + "_" + std::to_string(counter++) +
                 path_.extension().string()))
             .string();
  slot_ = register_temporary(tmp_.c_str());
  fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd_ < 0) {
    const int err = errno;
    unregister(slot_);
    slot_ = -1;
    throw OutputError(short_text(path_.string(), 400) + ": cannot create a file in '" +
                      short_text(dir.empty() ? "." : dir.string(), 400) + "': " + reason(err));
  }
}

StagedFile::StagedFile(StagedFile&& o) noexcept : path_(std::move(o.path_)), fd_(o.fd_), committed_(o.committed_) {
  // The table holds a pointer into the string: re-register the moved-to copy.
  const bool had = o.slot_ >= 0;
  unregister(o.slot_);
  tmp_ = std::move(o.tmp_);
  slot_ = had ? register_temporary(tmp_.c_str()) : -1;
  o.slot_ = -1;
  o.fd_ = -1;
  o.committed_ = true;  // nothing left for the moved-from object to remove
}

StagedFile::~StagedFile() { release(); }

void StagedFile::release() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!committed_ && !tmp_.empty()) ::unlink(tmp_.c_str());
  unregister(slot_);
  slot_ = -1;
}

void StagedFile::write(std::string_view bytes) {
  if (fd_ < 0) throw OutputError(short_text(path_.string(), 400) + ": write after close");
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd_, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      throw OutputError(short_text(path_.string(), 400) + ": write failed: " + reason(err));
    }
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

void StagedFile::close() {
  if (fd_ < 0) return;
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0)
    throw OutputError(short_text(path_.string(), 400) + ": write failed on close: " + reason(errno));
}

void StagedFile::commit() {
  close();
  if (committed_) return;
  std::error_code ec;
  if (fs::is_directory(path_, ec)) throw OutputError(short_text(path_.string(), 400) + ": is a directory");
  if (::rename(tmp_.c_str(), path_.c_str()) != 0)
    throw OutputError(short_text(path_.string(), 400) + ": cannot move into place: " + reason(errno));
  committed_ = true;
  unregister(slot_);
  slot_ = -1;
}

void commit_all(std::initializer_list<StagedFile*> files) {
  for (StagedFile* f : files)
    if (f) f->close();  // every write is checked before the first rename
  const HeldSignals held;
  for (StagedFile* f : files)
    if (f) f->commit();
}

void write_files_together(const std::vector<std::pair<fs::path, std::string>>& files) {
  const HeldSignals held;
  std::size_t done = 0;
  try {
    for (; done < files.size(); ++done) write_file_atomically(files[done].first, files[done].second);
  } catch (...) {
    std::error_code ec;
    for (std::size_t i = 0; i < done; ++i) fs::remove(files[i].first, ec);
    throw;
  }
}

void write_file_atomically(const fs::path& path, std::string_view bytes) {
  StagedFile f(path);
  f.write(bytes);
  f.commit();
}

}  // namespace parz
