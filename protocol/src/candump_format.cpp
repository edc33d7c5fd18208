#include "auv/protocol/candump_format.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cstring>

#include "auv/protocol/text_codec.hpp"

namespace auv::proto {

namespace {
constexpr std::uint32_t kCanErrFlag = 0x20000000U;
constexpr char kHex[] = "0123456789ABCDEF";

bool parse_hex(std::string_view s, std::uint32_t& out) {
  if (s.empty() || s.size() > 8) {
    return false;
  }
  std::uint32_t v = 0;
  for (const char c : s) {
    const int h = hex_digit_value(c);
    if (h < 0) {
      return false;
    }
    v = (v << 4U) | static_cast<std::uint32_t>(h);
  }
  out = v;
  return true;
}

bool all_digits(std::string_view s) {
  for (const char c : s) {
    if (c < '0' || c > '9') {
      return false;
    }
  }
  return !s.empty();
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) {
    s.remove_prefix(1);
  }
  while (!s.empty() &&
         (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\n')) {
    s.remove_suffix(1);
  }
  return s;
}
}  // namespace

namespace {
// "ID#DATA" into buf (capacity >= 8 + 1 + 16 + 1); returns the length, NUL-terminated.
std::size_t put_candump_frame(char* buf, const CanFrame& frame) {
  std::size_t n = 0;
  const auto hex = [&](std::uint32_t value, int digits) {
    for (int i = digits - 1; i >= 0; --i) {
      buf[n++] = kHex[(value >> (4 * i)) & 0xFU];
    }
  };
  if (frame.error) {
    hex(kCanErrFlag | (frame.id & kMaxExtendedId), 8);
  } else if (frame.extended) {
    hex(frame.id & kMaxExtendedId, 8);
  } else {
    hex(frame.id & kMaxStandardId, 3);
  }
  buf[n++] = '#';
  if (frame.rtr && !frame.error) {
    buf[n++] = 'R';
    // can-utils 2020.11 prints a non-zero RTR DLC as one hex digit after the R.
    if (frame.len > 0 && frame.len <= kMaxDataLength) {
      buf[n++] = kHex[frame.len];
    }
    buf[n] = '\0';
    return n;
  }
  const std::uint8_t len = frame.len <= kMaxDataLength ? frame.len : kMaxDataLength;
  for (std::uint8_t i = 0; i < len; ++i) {
    hex(frame.data[i], 2);
  }
  buf[n] = '\0';
  return n;
}
}  // namespace

std::string format_candump_frame(const CanFrame& frame) {
  char buf[32];
  return std::string(buf, put_candump_frame(buf, frame));
}

std::size_t format_candump_line_to(char* buf, std::size_t capacity, std::int64_t wall_time_ns,
                                   std::string_view interface, const CanFrame& frame) {
  if (capacity < candump_line_capacity(interface.size())) {
    return 0;
  }
  const std::int64_t sec = wall_time_ns / 1'000'000'000;
  const std::int64_t usec = (wall_time_ns % 1'000'000'000) / 1000;
  // snprintf of integers into a caller's buffer does not allocate (glibc).
  const int stamp = std::snprintf(buf, 48, "(%010lld.%06lld) ", static_cast<long long>(sec),
                                  static_cast<long long>(usec));
  if (stamp <= 0 || stamp >= 48) {
    return 0;
  }
  std::size_t n = static_cast<std::size_t>(stamp);
  std::memcpy(buf + n, interface.data(), interface.size());
  n += interface.size();
  buf[n++] = ' ';
  n += put_candump_frame(buf + n, frame);
  return n;
}

std::string format_candump_line(std::int64_t wall_time_ns, std::string_view interface,
                                const CanFrame& frame) {
  std::string s(candump_line_capacity(interface.size()), '\0');
  s.resize(format_candump_line_to(s.data(), s.size(), wall_time_ns, interface, frame));
  return s;
}

namespace {

/// "seconds.fraction" (digits only, at most 9 fraction digits, at most kMaxCandumpSeconds) to ns.
bool parse_candump_stamp(std::string_view stamp, std::int64_t& wall_time_ns, std::string& error) {
  const std::size_t dot = stamp.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot + 1 >= stamp.size() ||
      stamp.size() - dot - 1 > 9) {
    error = "timestamp is not seconds.fraction";
    return false;
  }
  // Digits only on both sides: no sign (a negative time is not a wall time), no '+', no space.
  const std::string_view sec_text = stamp.substr(0, dot);
  const std::string_view frac_text = stamp.substr(dot + 1);
  if (!all_digits(sec_text) || !all_digits(frac_text)) {
    error = "timestamp is not seconds.fraction (digits only, not negative)";
    return false;
  }
  // Leading zeros are allowed (candump pads to 10 digits); the value must fit int64 ns.
  std::string_view sec_digits = sec_text;
  while (sec_digits.size() > 1 && sec_digits.front() == '0') {
    sec_digits.remove_prefix(1);
  }
  std::int64_t sec = 0;
  const auto r1 = std::from_chars(sec_digits.data(), sec_digits.data() + sec_digits.size(), sec);
  if (r1.ec != std::errc{} || r1.ptr != sec_digits.data() + sec_digits.size() ||
      sec > kMaxCandumpSeconds) {
    error = "timestamp above " + std::to_string(kMaxCandumpSeconds) + " s";
    return false;
  }
  std::int64_t frac = 0;
  for (const char c : frac_text) {
    frac = frac * 10 + (c - '0');
  }
  for (std::size_t i = frac_text.size(); i < 9; ++i) {
    frac *= 10;
  }
  wall_time_ns = sec * 1'000'000'000 + frac;
  return true;
}

/// A 3-digit standard or 8-digit extended (or error-flagged) identifier into `f`.
bool parse_candump_id(std::string_view id_text, CanFrame& f, std::string& error) {
  std::uint32_t id = 0;
  if (!parse_hex(id_text, id) || (id_text.size() != 3 && id_text.size() != 8)) {
    error = "identifier must be 3 (standard) or 8 (extended) hex digits";
    return false;
  }
  if (id_text.size() == 8) {
    if ((id & kCanErrFlag) != 0) {
      f.error = true;
      f.id = id & kMaxExtendedId;
    } else {
      if (id > kMaxExtendedId) {
        error = "extended identifier above 0x1FFFFFFF";
        return false;
      }
      f.extended = true;
      f.id = id;
    }
  } else {
    if (id > kMaxStandardId) {
      error = "standard identifier above 0x7FF";
      return false;
    }
    f.id = id;
  }
  return true;
}

/// What follows '#': FD refused, R[len] a remote frame, else up to 8 hex bytes ('.' allowed).
bool parse_candump_data(std::string_view data_text, CanFrame& f, std::string& error) {
  if (!data_text.empty() && data_text.front() == '#') {
    error = "CAN FD frames (##) are not supported";
    return false;
  }
  if (!data_text.empty() && (data_text.front() == 'R' || data_text.front() == 'r')) {
    if (f.error) {
      // candump prints an error frame's data, never R: such a line would not come back the same.
      error = "an error frame cannot be a remote frame";
      return false;
    }
    f.rtr = true;
    data_text.remove_prefix(1);
    if (!data_text.empty()) {
      const int dlc = hex_digit_value(data_text.front());
      if (data_text.size() != 1 || dlc < 0 || dlc > kMaxDataLength) {
        error = "bad remote frame length";
        return false;
      }
      f.len = static_cast<std::uint8_t>(dlc);
    }
    return true;
  }
  std::uint8_t len = 0;
  while (!data_text.empty()) {
    if (data_text.front() == '.') {  // cansend-style separators
      data_text.remove_prefix(1);
      continue;
    }
    if (data_text.size() < 2 || len >= kMaxDataLength) {
      error = len >= kMaxDataLength ? "more than 8 data bytes" : "odd number of hex digits";
      return false;
    }
    const int hi = hex_digit_value(data_text[0]);
    const int lo = hex_digit_value(data_text[1]);
    if (hi < 0 || lo < 0) {
      error = "data is not hex";
      return false;
    }
    f.data[len++] = static_cast<std::uint8_t>((hi << 4) | lo);
    data_text.remove_prefix(2);
  }
  f.len = len;
  return true;
}

}  // namespace

bool parse_candump_line(std::string_view line, CandumpRecord& out, std::string& error) {
  line = trim(line);
  if (line.size() < 3 || line.front() != '(') {
    error = "expected '(' timestamp";
    return false;
  }
  const std::size_t close = line.find(')');
  if (close == std::string_view::npos) {
    error = "unterminated timestamp";
    return false;
  }
  if (!parse_candump_stamp(line.substr(1, close - 1), out.wall_time_ns, error)) {
    return false;
  }
  std::string_view rest = trim(line.substr(close + 1));
  const std::size_t space = rest.find_first_of(" \t");
  if (space == std::string_view::npos) {
    error = "expected interface and frame";
    return false;
  }
  out.interface.assign(rest.substr(0, space));
  const std::string_view frame_text = trim(rest.substr(space));
  const std::size_t hash = frame_text.find('#');
  if (hash == std::string_view::npos) {
    error = "expected ID#DATA";
    return false;
  }
  CanFrame f{};
  if (!parse_candump_id(frame_text.substr(0, hash), f, error) ||
      !parse_candump_data(frame_text.substr(hash + 1), f, error)) {
    return false;
  }
  out.frame = f;
  return true;
}

bool is_blank_candump_line(std::string_view line) {
  return trim(line).empty();
}

}  // namespace auv::proto
