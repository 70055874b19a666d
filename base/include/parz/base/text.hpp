// User text quoted in a message: cut to a readable length with its byte count, control and
// non-ASCII bytes written \xNN, so that a NUL cannot end a message early and a message stays
// one line however hostile the input.
#pragma once
#include <cstddef>
#include <string>
#include <string_view>

namespace parz {

/// `s` cut to at most `max` bytes for an error line ("abc... (12345 bytes)").
std::string short_text(std::string_view s, std::size_t max = 80);

}  // namespace parz
