// candump log files, exactly in the format of Debian 12 can-utils (2020.11) `candump -l` and
// `candump -L`, which canplayer and python-can's can.LogReader read:
//     (1436509052.249713) vcan0 123#DEADBEEF
//     (1436509052.249800) vcan0 12345678#0011      (extended: 8 hex digits)
//     (1436509052.249900) vcan0 123#R              (remote frame)
//     (1436509052.250000) vcan0 20000004#0004000000000000   (error frame: CAN_ERR_FLAG in id)
// Timestamps are wall time, seconds with 6 decimals. Hex is upper case on output, either case on
// input. The reader and writer use stdio: use them from a logger thread or tool, never from the
// control loop. The loop side is LoggingCanBus over a FrameLog (a fixed ring, no stdio, no
// allocation); a logger thread (hal::LogThread) drains the FrameLog into a CandumpWriter.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "auv/hal/can_bus.hpp"
#include "auv/hal/spsc_ring.hpp"
#include "auv/protocol/can_frame.hpp"
#include "auv/protocol/candump_format.hpp"

namespace auv::hal {

using proto::candump_line_capacity;
using proto::CandumpRecord;
using proto::format_candump_line;
using proto::format_candump_line_to;
using proto::kMaxCandumpLineLength;
using proto::parse_candump_line;

class CandumpWriter {
 public:
  CandumpWriter() = default;
  ~CandumpWriter();
  CandumpWriter(const CandumpWriter&) = delete;
  CandumpWriter& operator=(const CandumpWriter&) = delete;

  /// Create/truncate `path`. false with errno text in `error` on failure. The file gets a 64 KiB
  /// stdio buffer allocated here, so write() never allocates (stdio would on the first write).
  bool open(const std::string& path, std::string& error);
  /// Write to an already open stream (e.g. stdout); not owned.
  void attach(std::FILE* stream);
  /// Append one record; false on a write error (counted in write_errors()). Never allocates
  /// after open() (attach(): after the stream's own first write).
  bool write(std::int64_t wall_time_ns, std::string_view interface, const CanFrame& frame);
  bool flush();
  void close();
  std::uint64_t written() const { return written_; }
  std::uint64_t write_errors() const { return write_errors_; }

 private:
  std::FILE* file_ = nullptr;
  bool owned_ = false;
  std::unique_ptr<char[]> buffer_;  ///< stdio buffer of an owned file (outlives fclose)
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

 private:
  std::vector<RxFrame> frames_;
  std::size_t next_ = 0;
  bool paced_ = false;
  std::int64_t now_ns_ = 0;
  BusStats stats_{};
};

/// Which way a logged frame crossed the bus.
enum class FrameDirection : std::uint8_t { kReceived = 0, kSent = 1 };

/// One logged frame as the loop hands it over: fixed size, trivially copyable.
struct FrameLogRecord {
  std::int64_t wall_time_ns = 0;  ///< the frame's own time, wall clock (CLOCK_REALTIME) ns
  CanFrame frame{};
  FrameDirection direction = FrameDirection::kReceived;
};

/// Records a FrameLog holds before a push is refused: 4096 * 32 B = 128 KiB, about 4 s of
/// auv-fw's traffic (about 1000 frames/s at the shipped 50 ms period) if the writer stalls.
inline constexpr std::size_t kFrameLogCapacity = 4096;

/// The hand-over between the loop (producer: push(), through LoggingCanBus) and the logger
/// (consumer: drain(), on one other thread, or on the same thread when nothing runs one).
/// push() never blocks, allocates or calls the OS; a push into a full ring is refused and counted
/// (dropped()). drain() formats and writes every waiting record in push order through the
/// CandumpWriter, which must be used by the consumer only.
class FrameLog {
 public:
  /// `writer` must outlive the FrameLog; `interface` is the name written on every line.
  FrameLog(CandumpWriter& writer, std::string interface);
  FrameLog(const FrameLog&) = delete;
  FrameLog& operator=(const FrameLog&) = delete;

  /// Producer side. False (and counted in dropped()) when the ring is full.
  bool push(const FrameLogRecord& record) noexcept { return ring_.try_push(record); }
  /// Consumer side: writes every waiting record, then (with `flush`) flushes the writer if any
  /// was written. Returns the records taken from the ring. Allocation-free once the writer's
  /// buffer exists.
  std::size_t drain(bool flush = true);
  /// Start-up only (allocates the hold buffer). With a window > 0, drain() holds each record
  /// until one `window_ns` newer has arrived and writes the held ones in time order, so the log
  /// is in time order (auv-fw: 100 ms, two periods); call finish() at the end. 0 (default):
  /// records are written in push order at once.
  void set_reorder_window_ns(std::int64_t window_ns);
  /// Writes every record still held or waiting, in time order, and flushes (after the last push).
  void finish();
  /// Records that came later than the window (written before an earlier one: out of order).
  std::uint64_t late_records() const { return late_records_; }

  /// Pushes refused because the ring was full (frames missing from the log).
  std::uint64_t dropped() const noexcept { return ring_.dropped(); }
  /// Records taken from the ring by drain() (written or counted as write errors).
  std::uint64_t drained() const noexcept { return drained_.load(std::memory_order_relaxed); }
  /// Records waiting (a snapshot).
  std::size_t pending() const noexcept { return ring_.size(); }
  const std::string& interface() const { return interface_; }

 private:
  void write_held(std::size_t count);
  SpscRing<FrameLogRecord, kFrameLogCapacity> ring_;
  CandumpWriter& writer_;
  std::string interface_;
  std::atomic<std::uint64_t> drained_{0};
  // Consumer side only (drain, finish).
  std::int64_t reorder_window_ns_ = 0;
  std::vector<FrameLogRecord> held_;
  std::int64_t newest_ns_ = std::numeric_limits<std::int64_t>::min();
  std::int64_t last_written_ns_ = std::numeric_limits<std::int64_t>::min();
  std::uint64_t late_records_ = 0;
};

/// How LoggingCanBus stamps the frames it sends.
enum class TxStamp : std::uint8_t {
  kClock,    ///< epoch_ns + hal::monotonic_ns() read at each send (real time, auv-fw)
  kBusTime,  ///< epoch_ns + the time given by set_time_ns() (lock-step simulations, tests)
};

/// CanBus decorator that records every frame sent and received through it to a candump log
/// (sent frames are logged as candump would see them on the wire), each with its own time:
///   received: RxFrame::wall_time_ns when the inner bus gives one (SocketCAN's kernel receive
///             time), else epoch_ns + RxFrame::timestamp_ns (virtual bus: the bus time);
///   sent:     per TxStamp (a clock read at the send, or the bus time).
/// Only frames the inner bus accepted (kSent) or returned are logged.
///
/// With a FrameLog (the real-time form): send() and receive() push one FrameLogRecord into the
/// FrameLog's ring and nothing else: no allocation, no stdio, no lock; a full ring drops the
/// record and counts it (FrameLog::dropped()), the frame itself still goes through. A logger
/// thread drains the FrameLog (hal::LogThread).
/// With a CandumpWriter (the synchronous form, for tools and lock-step simulations with no
/// logger thread): the same records go through an internal FrameLog that is drained inside each
/// send()/receive() on the calling thread, so the log is complete when the call returns.
class LoggingCanBus final : public CanBus {
 public:
  LoggingCanBus(CanBus& inner, FrameLog& log, std::int64_t epoch_ns, TxStamp tx_stamp);
  /// Synchronous form; sends stamped with the bus time (TxStamp::kBusTime).
  LoggingCanBus(CanBus& inner, CandumpWriter& writer, std::string interface, std::int64_t epoch_ns);
  SendResult send(const CanFrame& frame) override;
  bool receive(RxFrame& out) override;
  BusStats stats() const override { return inner_.stats(); }
  /// Bus time used for sent frames with TxStamp::kBusTime, ns on the same clock as
  /// RxFrame::timestamp_ns. Ignored with TxStamp::kClock.
  void set_time_ns(std::int64_t t_ns) { now_ns_ = t_ns; }
  /// Records refused by a full ring (synchronous form: always 0).
  std::uint64_t dropped() const { return log_->dropped(); }

 private:
  void record(const CanFrame& frame, std::int64_t wall_time_ns, FrameDirection direction);

  CanBus& inner_;
  std::unique_ptr<FrameLog> own_log_;  ///< synchronous form only
  FrameLog* log_;
  std::int64_t epoch_ns_;
  TxStamp tx_stamp_;
  bool synchronous_;
  std::int64_t now_ns_ = 0;
};

}  // namespace auv::hal
