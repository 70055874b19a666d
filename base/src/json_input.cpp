#include "parz/base/json_input.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include "parz/base/error.hpp"

namespace parz {
namespace fs = std::filesystem;
using json = nlohmann::json;

std::string short_dump(const json& v, std::size_t max) {
  return short_text(v.dump(-1, ' ', false, json::error_handler_t::replace), max);
}

std::string dump_for_file(const json& v, int indent) {
  return v.dump(indent, ' ', false, json::error_handler_t::replace);
}

namespace {

// One open container while parsing: its keys so far (objects) or its element count (arrays).
struct Container {
  bool object = false;
  std::set<std::string> keys;
  std::string key;  // the member being parsed
  std::size_t index = 0;
};

std::string path_of(const std::vector<Container>& stack) {
  std::string p;
  for (const Container& f : stack) {
    if (f.object) p += (p.empty() ? "" : ".") + f.key;
    else p += "[" + std::to_string(f.index) + "]";
  }
  return p;
}

}  // namespace

json parse_json(std::string_view text, const std::string& source) {
  std::vector<Container> stack;
  auto element_done = [&] {
    if (!stack.empty() && !stack.back().object) ++stack.back().index;
  };
  const json::parser_callback_t cb = [&](int /*depth*/, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
      case json::parse_event_t::array_start:
        if (stack.size() >= static_cast<std::size_t>(kMaxJsonDepth))
          throw InputError(source + ": JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels" +
                           (stack.empty() ? "" : " at " + short_text(path_of(stack), 200)) +
                           " (nothing this program reads needs more)");
        stack.push_back(Container{event == json::parse_event_t::object_start, {}, {}, 0});
        break;
      case json::parse_event_t::key: {
        Container& f = stack.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second)
          throw InputError(source + ": " + short_text(path_of(stack), 200) +
                           ": key given twice (JSON objects need unique keys)");
        break;
      }
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        stack.pop_back();
        element_done();
        break;
      case json::parse_event_t::value: element_done(); break;
    }
    return true;
  };
  try {
    return json::parse(text.begin(), text.end(), cb);
  } catch (const json::parse_error& e) {
    // e.what() quotes the text last read, which can be megabytes: cut it.
    throw InputError(source + ": malformed JSON: " + short_text(e.what(), 240));
  } catch (const json::out_of_range& e) {
    throw InputError(source + ": " + short_text(e.what(), 160) + " (numbers must be finite and fit a double)");
  } catch (const json::exception& e) {
    throw InputError(source + ": malformed JSON: " + short_text(e.what(), 240));
  }
}

std::string read_regular_file(const fs::path& path, const std::string& kind, std::uint64_t max_bytes) {
  const std::string name = short_text(path.string(), 400);
  // O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    if (e == ENOENT) throw InputError(name + ": cannot open " + kind + " (not found)");
    throw InputError(name + ": cannot open " + kind + ": " + std::strerror(e));
  }
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw InputError(name + ": cannot stat " + kind + ": " + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw InputError(name + ": is a directory, not a " + kind);
  if (!S_ISREG(st.st_mode))
    throw InputError(name + ": not a regular file (" +
                     std::string(S_ISFIFO(st.st_mode)                         ? "a FIFO"
                                 : S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode) ? "a device"
                                                                              : "a socket or other special file") +
                     "); a " + kind + " must be a regular file");
  const auto size = static_cast<std::uint64_t>(st.st_size);
  if (size > max_bytes)
    throw InputError(name + ": " + std::to_string(size) + " bytes, more than the " + std::to_string(max_bytes >> 20) +
                     " MiB a " + kind + " may have");
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  std::string text(static_cast<std::size_t>(size), '\0');
  std::size_t got = 0;
  while (got < text.size()) {
    const ssize_t n = ::read(fd, text.data() + got, text.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw InputError(name + ": read error: " + std::strerror(errno));
    if (n == 0) break;  // the file shrank while being read
    got += static_cast<std::size_t>(n);
  }
  text.resize(got);
  return text;
}

json read_json_file(const fs::path& path, const std::string& kind) {
  return parse_json(read_regular_file(path, kind, kMaxJsonBytes), short_text(path.string(), 400));
}

}  // namespace parz
