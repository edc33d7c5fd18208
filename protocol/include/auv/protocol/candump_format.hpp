// The candump text format, exactly as Debian 12 can-utils (2020.11) `candump -l` and `candump -L`
// write it and canplayer and python-can's can.LogReader read it:
//     (1436509052.249713) vcan0 123#DEADBEEF
//     (1436509052.249800) vcan0 12345678#0011      (extended: 8 hex digits)
//     (1436509052.249900) vcan0 123#R              (remote frame)
//     (1436509052.250000) vcan0 20000004#0004000000000000   (error frame: CAN_ERR_FLAG in id)
// Timestamps are wall time, seconds with 6 decimals. Hex is upper case on output, either case on
// input. Pure text functions, no I/O: the files (CandumpWriter, CandumpReader, the replay bus and
// the loop's FrameLog) are hal/'s (auv/hal/candump_log.hpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "auv/protocol/can_frame.hpp"

namespace auv::proto {

/// Format one frame as candump's "ID#DATA" text (no timestamp, no interface).
std::string format_candump_frame(const CanFrame& frame);
/// One full log line without the trailing newline.
std::string format_candump_line(std::int64_t wall_time_ns, std::string_view interface,
                                const CanFrame& frame);
/// Longest line format_candump_line_to() writes for an interface name of `interface_size` bytes
/// (timestamp, separators, 8-digit id, 16 data digits, terminating NUL).
constexpr std::size_t candump_line_capacity(std::size_t interface_size) {
  return 48U + interface_size + 8U + 1U + 16U + 1U;
}
/// The same bytes as format_candump_line() written into `buf` (NUL-terminated, no newline),
/// without allocating. Returns the line's length, or 0 if `capacity` is too small (see
/// candump_line_capacity()).
std::size_t format_candump_line_to(char* buf, std::size_t capacity, std::int64_t wall_time_ns,
                                   std::string_view interface, const CanFrame& frame);

struct CandumpRecord {
  std::int64_t wall_time_ns = 0;
  std::string interface;
  CanFrame frame{};
};

/// Latest timestamp a log line may carry, s: the largest whole second whose every ns still fits
/// CandumpRecord::wall_time_ns (int64).
inline constexpr std::int64_t kMaxCandumpSeconds = 9'223'372'035;
/// Longest line CandumpReader reads (a candump line is under 100 characters); longer ones are
/// malformed.
inline constexpr std::size_t kMaxCandumpLineLength = 512;

/// Parse one log line. false (and a reason in `error`) for anything candump would not write:
/// the timestamp is "(SECONDS.FRACTION)" with digits only (never negative), 1 to 9 fraction
/// digits and SECONDS <= kMaxCandumpSeconds. Round trip: for every accepted line L,
/// format_candump_line() of the record is a line this function accepts, giving the same record
/// with the time truncated to whole microseconds (candump's 6 decimals).
bool parse_candump_line(std::string_view line, CandumpRecord& out, std::string& error);
/// true when `line` holds nothing but spaces, tabs, CR and LF (a reader skips such lines).
bool is_blank_candump_line(std::string_view line);

}  // namespace auv::proto
