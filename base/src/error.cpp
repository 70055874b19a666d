#include "parz/base/error.hpp"

#include <filesystem>

namespace parz {

void check_failed(const char* expr, const char* file, int line, const std::string& message) {
  std::string where = file;
  const auto slash = where.find_last_of('/');
  if (slash != std::string::npos) where.erase(0, slash + 1);
  throw InternalError(where + ":" + std::to_string(line) + ": check `" + expr + "` failed: " + message);
}

ErrorClass classify_error(const std::exception& e) {
  if (dynamic_cast<const InputError*>(&e) || dynamic_cast<const std::bad_alloc*>(&e))
    return {ErrorKind::input, "error"};
  if (dynamic_cast<const UsageError*>(&e)) return {ErrorKind::usage, "error"};
  if (dynamic_cast<const OutputError*>(&e) || dynamic_cast<const std::filesystem::filesystem_error*>(&e))
    return {ErrorKind::output, "error"};
  return {ErrorKind::internal, "internal error"};
}

}  // namespace parz
