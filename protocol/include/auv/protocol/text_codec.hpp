// Small text helpers the tools and writers share: a JSON string (its body, or quoted), and one
// hex digit.
// Pure functions, no OS; cold paths (reports, log readers, key files), so json_escape allocates.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

namespace auv::proto {

/// The body of a JSON string holding `s`: `"` and `\` escaped, \n and \t as themselves, every
/// other control character as \u00XX; all other bytes copied (UTF-8 passes through).
inline std::string json_escape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out;
}

/// `s` as a JSON string: json_escape(s) between double quotes.
inline std::string json_string(std::string_view s) {
  return "\"" + json_escape(s) + "\"";
}

/// The value 0-15 of one hex digit (either case), or -1 for any other character.
constexpr int hex_digit_value(char c) {
  if (c >= '0' && c <= '9') {
    return c - '0';
  }
  if (c >= 'a' && c <= 'f') {
    return c - 'a' + 10;
  }
  if (c >= 'A' && c <= 'F') {
    return c - 'A' + 10;
  }
  return -1;
}

}  // namespace auv::proto
