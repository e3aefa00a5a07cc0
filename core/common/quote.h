// boundedQuote(): how parsers' error messages show the text they refuse. Input can be
// arbitrarily long or binary (a corrupted file, a fuzzer), and a message that repeats a
// megabyte field, or raw control bytes, helps nobody: at most `max_chars` characters are
// shown, non-printable bytes as \xNN, and a cut quote names the full length.
//
//   boundedQuote("abc")                 -> 'abc'
//   boundedQuote(std::string(50, 'x'))  -> 'xxx...x...' (50 chars)   with 40 x shown
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace canopy {

inline constexpr std::size_t kMaxQuotedChars = 40;

inline std::string boundedQuote(std::string_view text, std::size_t max_chars = kMaxQuotedChars) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out = "'";
  const std::size_t shown = text.size() <= max_chars ? text.size() : max_chars;
  for (std::size_t i = 0; i < shown; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f) {
      out.push_back(static_cast<char>(c));
    } else {
      out += "\\x";
      out.push_back(kHex[c >> 4]);
      out.push_back(kHex[c & 0xf]);
    }
  }
  if (shown < text.size()) {
    out += "...' (" + std::to_string(text.size()) + " chars)";
  } else {
    out.push_back('\'');
  }
  return out;
}

}  // namespace canopy
