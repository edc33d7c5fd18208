// candump log files, exactly in the format of Debian 12 can-utils (2020.11) `candump -l` and
// `candump -L`, which canplayer and python-can's can.LogReader read:
//     (1436509052.249713) vcan0 123#DEADBEEF
//     (1436509052.249800) vcan0 12345678#0011      (extended: 8 hex digits)
//     (1436509052.249900) vcan0 123#R              (remote frame)
//     (1436509052.250000) vcan0 20000004#0004000000000000   (error frame: CAN_ERR_FLAG in id)
// Timestamps are wall time, seconds with 6 decimals. Hex is upper case on output, either case on
// input. Not real-time safe (stdio): use it from a logger or tool, not from the control loop.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "auv/hal/can_bus.hpp"
#include "auv/hal/can_frame.hpp"

namespace auv::hal {

/// Format one frame as candump's "ID#DATA" text (no timestamp, no interface).
std::string format_candump_frame(const CanFrame& frame);
/// One full log line without the trailing newline.
std::string format_candump_line(std::int64_t wall_time_ns, std::string_view interface,
                                const CanFrame& frame);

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

class CandumpWriter {
 public:
  CandumpWriter() = default;
  ~CandumpWriter();
  CandumpWriter(const CandumpWriter&) = delete;
  CandumpWriter& operator=(const CandumpWriter&) = delete;

  /// Create/truncate `path`. false with errno text in `error` on failure.
  bool open(const std::string& path, std::string& error);
  /// Write to an already open stream (e.g. stdout); not owned.
  void attach(std::FILE* stream);
  /// Append one record; false on a write error (counted in write_errors()).
  bool write(std::int64_t wall_time_ns, std::string_view interface, const CanFrame& frame);
  bool flush();
  void close();
  std::uint64_t written() const { return written_; }
  std::uint64_t write_errors() const { return write_errors_; }

 private:
  std::FILE* file_ = nullptr;
  bool owned_ = false;
  std::uint64_t written_ = 0;
  std::uint64_t write_errors_ = 0;
};

class CandumpReader {
 public:
  CandumpReader() = default;
  ~CandumpReader();
  CandumpReader(const CandumpReader&) = delete;
  CandumpReader& operator=(const CandumpReader&) = delete;

  /// Open `path` for reading. false with `error` ("PATH: " and the errno text, or "PATH: is a
  /// directory, not a candump log") when it cannot be read.
  bool open(const std::string& path, std::string& error);
  /// Read from an already open stream (e.g. stdin); not owned.
  void attach(std::FILE* stream);
  /// Next record. Returns false at end of file or on a read error (read_error()). Malformed
  /// lines (including lines longer than kMaxCandumpLineLength) are skipped and counted; the last
  /// one's number and reason are kept (bad_lines(), last_error()). Empty lines are ignored.
  bool next(CandumpRecord& out);
  std::uint64_t line_number() const { return line_number_; }
  std::uint64_t bad_lines() const { return bad_lines_; }
  const std::string& last_error() const { return last_error_; }
  /// Why reading stopped early (errno text, e.g. "Is a directory" for a directory given as a
  /// stream); empty when next() returned false at the end of the input.
  const std::string& read_error() const { return read_error_; }
  void close();

 private:
  std::FILE* file_ = nullptr;
  bool owned_ = false;
  std::uint64_t line_number_ = 0;
  std::uint64_t bad_lines_ = 0;
  std::string last_error_;
  std::string read_error_;
  std::string line_;
};

/// A CanBus that plays back a candump log: receive() yields the logged frames in order, send()
/// accepts and discards (counted in tx_frames). The log is read completely by open() (start-up);
/// receive() and send() then never allocate. Time: RxFrame::timestamp_ns is the frame's log time
/// minus the first frame's, wall_time_ns the log time itself. With pacing on, receive() holds
/// back frames whose log time is later than the time given by set_time_ns(), so a lock-step
/// simulation or firmware test consumes the log at its recorded rate.
class CandumpReplayBus final : public CanBus {
 public:
  /// Load `path`; only frames logged on `interface` when it is not empty. false with the reason
  /// (missing file, or the number of malformed lines and the last one's error).
  bool open(const std::string& path, std::string& error, const std::string& interface = "");
  SendResult send(const CanFrame& frame) override;
  bool receive(RxFrame& out) override;
  BusStats stats() const override { return stats_; }

  void set_pacing(bool paced) { paced_ = paced; }
  /// Replay time, ns since the first logged frame (used with pacing).
  void set_time_ns(std::int64_t t_ns) { now_ns_ = t_ns; }
  std::size_t size() const { return frames_.size(); }
  std::size_t remaining() const { return frames_.size() - next_; }
  void rewind() { next_ = 0; }

 private:
  std::vector<RxFrame> frames_;
  std::size_t next_ = 0;
  bool paced_ = false;
  std::int64_t now_ns_ = 0;
  BusStats stats_{};
};

/// CanBus decorator that records every frame sent and received through it to a candump log
/// (sent frames are logged as candump would see them on the wire). For tools and simulations;
/// the stdio write makes it not real-time safe. Wall time is taken from `wall_time_ns` when the
/// inner bus gives none (virtual bus): wall = epoch_ns + RxFrame::timestamp_ns.
class LoggingCanBus final : public CanBus {
 public:
  LoggingCanBus(CanBus& inner, CandumpWriter& writer, std::string interface, std::int64_t epoch_ns);
  SendResult send(const CanFrame& frame) override;
  bool receive(RxFrame& out) override;
  BusStats stats() const override { return inner_.stats(); }
  /// Time used for sent frames, ns on the same clock as RxFrame::timestamp_ns.
  void set_time_ns(std::int64_t t_ns) { now_ns_ = t_ns; }

 private:
  CanBus& inner_;
  CandumpWriter& writer_;
  std::string interface_;
  std::int64_t epoch_ns_;
  std::int64_t now_ns_ = 0;
};

}  // namespace auv::hal
