// Text from a user quoted in an error message (internal to parz::scheduling): cut to a
// readable length with the byte count, control and non-ASCII bytes written \xNN, so that a
// NUL cannot end the message early and a message stays one line. parz::sweep has its own
// short_text: the two modules depend on nothing of each other.
#pragma once
#include <string>
#include <string_view>

namespace parz::sched::detail {

inline std::string quote_text(std::string_view s, std::size_t max = 60) {
  std::string out;
  std::size_t i = 0;
  for (; i < s.size() && out.size() < max; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      static const char* hex = "0123456789abcdef";
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  if (i < s.size()) out += "... (" + std::to_string(s.size()) + " bytes)";
  return out;
}

}  // namespace parz::sched::detail
