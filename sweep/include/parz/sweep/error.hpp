// Errors raised by the kernel module at its boundary (loading, parsing, writing).
// Every message names what was wrong and where: the file, the byte offset or header line,
// the key, the valid range. Callers (the CLI) turn them into one line and an exit code.
#pragma once
#include <stdexcept>
#include <string>

namespace parz::sweep {

/// Bad input: a file, header, scene key or parameter that cannot be used as given.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An output that could not be written (nothing is left half-written when this is thrown).
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace parz::sweep
