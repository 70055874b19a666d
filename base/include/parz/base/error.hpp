// The project's errors, one class per cause, each with its exit status (ErrorKind). Every
// message names what was wrong and where: the file, the byte offset or header line, the key,
// the valid range. A program turns any of them into one line and an exit code through
// classify_error(), the one table of the mapping; Python turns them into its exceptions.
//
//   InputError     a file, header, scene key or value that cannot be used as given    exit 1
//   UsageError     an unknown command, option, policy or parameter, a bad argument    exit 2
//   OutputError    an output that could not be written (nothing left half-written)    exit 3
//   InternalError  a broken invariant or precondition inside the code: a bug          exit 4
//
// UsageError derives from std::invalid_argument and InternalError from std::logic_error, so
// a caller that catches the standard classes still catches them.
#pragma once
#include <new>
#include <stdexcept>
#include <string>

namespace parz {

/// Bad input: a file, header, scene key or parameter value that cannot be used as given.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A request that names something unknown or passes an argument outside its domain.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// An output that could not be written (nothing is left half-written when this is thrown).
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A programming error: a precondition or invariant of the code does not hold (PARZ_CHECK).
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

/// Throws InternalError "FILE:LINE: check `expr` failed: message".
[[noreturn]] void check_failed(const char* expr, const char* file, int line, const std::string& message);

/// What an exception means for the one who ran the program, and the exit status it gets.
enum class ErrorKind { input = 1, usage = 2, output = 3, internal = 4 };

struct ErrorClass {
  ErrorKind kind;
  const char* label;  ///< "error" or "internal error", for the message line
  int exit_code() const { return static_cast<int>(kind); }
};

/// The one table: InputError, std::bad_alloc -> input; UsageError -> usage; OutputError,
/// std::filesystem::filesystem_error -> output; anything else (InternalError, and a standard
/// exception no code of ours turned into one of these) -> internal.
ErrorClass classify_error(const std::exception& e);

}  // namespace parz

/// An internal precondition: InternalError (exit 4) naming the condition and place when false.
#define PARZ_CHECK(cond, message)                                            \
  do {                                                                       \
    if (!(cond)) ::parz::check_failed(#cond, __FILE__, __LINE__, (message)); \
  } while (false)
