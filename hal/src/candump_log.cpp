#include "auv/hal/candump_log.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <utility>

#include "auv/hal/clock.hpp"
#include "auv/protocol/text_codec.hpp"

namespace auv::hal {

CandumpWriter::~CandumpWriter() {
  close();
}

bool CandumpWriter::open(const std::string& path, std::string& error) {
  close();
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    error = path + ": " + std::strerror(errno);
    return false;
  }
  // Our own buffer, so that no write allocates one (glibc mallocs the stdio buffer lazily).
  constexpr std::size_t kBufferBytes = std::size_t{64} * 1024U;
  buffer_ = std::make_unique<char[]>(kBufferBytes);
  std::setvbuf(file_, buffer_.get(), _IOFBF, kBufferBytes);
  owned_ = true;
  return true;
}

void CandumpWriter::attach(std::FILE* stream) {
  close();
  file_ = stream;
  owned_ = false;
}

bool CandumpWriter::write(std::int64_t wall_time_ns, std::string_view interface,
                          const CanFrame& frame) {
  if (file_ == nullptr) {
    ++write_errors_;
    return false;
  }
  char line[candump_line_capacity(16) + 1];
  char* buf = line;
  std::unique_ptr<char[]> long_name;  // interface names longer than IFNAMSIZ: not on the loop
  if (interface.size() > 16) {
    long_name = std::make_unique<char[]>(candump_line_capacity(interface.size()) + 1);
    buf = long_name.get();
  }
  std::size_t n = format_candump_line_to(buf, candump_line_capacity(interface.size()), wall_time_ns,
                                         interface, frame);
  buf[n++] = '\n';
  if (std::fwrite(buf, 1, n, file_) != n) {
    ++write_errors_;
    return false;
  }
  ++written_;
  return true;
}

bool CandumpWriter::flush() {
  return file_ != nullptr && std::fflush(file_) == 0;
}

void CandumpWriter::close() {
  if (file_ != nullptr) {
    if (owned_) {
      if (std::fclose(file_) != 0) {
        ++write_errors_;
      }
    } else {
      std::fflush(file_);
    }
  }
  file_ = nullptr;
  owned_ = false;
  buffer_.reset();
}

CandumpReader::~CandumpReader() {
  close();
}

bool CandumpReader::open(const std::string& path, std::string& error) {
  close();
  file_ = std::fopen(path.c_str(), "r");
  if (file_ == nullptr) {
    error = path + ": " + std::strerror(errno);
    return false;
  }
  owned_ = true;
  struct stat st {};
  if (::fstat(::fileno(file_), &st) == 0 && S_ISDIR(st.st_mode)) {
    close();
    error = path + ": is a directory, not a candump log";
    return false;
  }
  return true;
}

void CandumpReader::attach(std::FILE* stream) {
  close();
  file_ = stream;
  owned_ = false;
}

void CandumpReader::close() {
  if (file_ != nullptr && owned_) {
    std::fclose(file_);
  }
  file_ = nullptr;
  owned_ = false;
}

bool CandumpReader::next(CandumpRecord& out) {
  if (file_ == nullptr) {
    return false;
  }
  for (;;) {
    line_.clear();
    int c = 0;
    bool any = false;
    bool too_long = false;
    while ((c = std::fgetc(file_)) != EOF) {
      any = true;
      if (c == '\n') {
        break;
      }
      if (line_.size() < kMaxCandumpLineLength) {
        line_.push_back(static_cast<char>(c));
      } else {
        too_long = true;  // read on to the newline, keep nothing more
      }
    }
    if (c == EOF && std::ferror(file_) != 0) {
      read_error_ = std::strerror(errno);
      return false;
    }
    if (!any) {
      return false;
    }
    ++line_number_;
    if (too_long) {
      ++bad_lines_;
      last_error_ = "line " + std::to_string(line_number_) + ": longer than " +
                    std::to_string(kMaxCandumpLineLength) + " characters";
      continue;
    }
    if (proto::is_blank_candump_line(line_)) {
      continue;
    }
    std::string error;
    if (parse_candump_line(line_, out, error)) {
      return true;
    }
    ++bad_lines_;
    last_error_ = "line " + std::to_string(line_number_) + ": " + error;
  }
}

bool CandumpReplayBus::open(const std::string& path, std::string& error,
                            const std::string& interface) {
  frames_.clear();
  next_ = 0;
  stats_ = BusStats{};
  CandumpReader reader;
  if (!reader.open(path, error)) {
    return false;
  }
  CandumpRecord rec;
  std::int64_t first_ns = 0;
  while (reader.next(rec)) {
    if (!interface.empty() && rec.interface != interface) {
      continue;
    }
    if (frames_.empty()) {
      first_ns = rec.wall_time_ns;
    }
    RxFrame rx{};
    rx.frame = rec.frame;
    rx.wall_time_ns = rec.wall_time_ns;
    rx.timestamp_ns = rec.wall_time_ns - first_ns;
    frames_.push_back(rx);
  }
  if (!reader.read_error().empty()) {
    error = path + ": " + reader.read_error();
    frames_.clear();
    return false;
  }
  if (reader.bad_lines() != 0) {
    error = path + ": " + std::to_string(reader.bad_lines()) +
            " malformed lines (last: " + reader.last_error() + ")";
    frames_.clear();
    return false;
  }
  return true;
}

SendResult CandumpReplayBus::send(const CanFrame& frame) {
  if (frame.len > kMaxDataLength) {
    ++stats_.tx_errors;
    return SendResult::kError;
  }
  ++stats_.tx_frames;
  return SendResult::kSent;
}

bool CandumpReplayBus::receive(RxFrame& out) {
  while (next_ < frames_.size()) {
    const RxFrame& f = frames_[next_];
    if (paced_ && f.timestamp_ns > now_ns_) {
      return false;
    }
    ++next_;
    if (f.frame.error) {
      ++stats_.error_frames;  // as SocketCanBus: consumed into stats, never returned
      continue;
    }
    out = f;
    ++stats_.rx_frames;
    return true;
  }
  return false;
}

FrameLog::FrameLog(CandumpWriter& writer, std::string interface)
    : writer_(writer), interface_(std::move(interface)) {}

void FrameLog::set_reorder_window_ns(std::int64_t window_ns) {
  reorder_window_ns_ = std::max<std::int64_t>(window_ns, 0);
  if (reorder_window_ns_ > 0) {
    held_.reserve(2 * kFrameLogCapacity);
  }
}

void FrameLog::write_held(std::size_t count) {
  for (std::size_t i = 0; i < count; ++i) {
    const FrameLogRecord& h = held_[i];
    (void)writer_.write(h.wall_time_ns, interface_, h.frame);  // failures: write_errors()
    last_written_ns_ = h.wall_time_ns;
  }
  held_.erase(held_.begin(), held_.begin() + static_cast<std::ptrdiff_t>(count));
}

std::size_t FrameLog::drain(bool flush) {
  std::size_t n = 0;
  FrameLogRecord r;
  if (reorder_window_ns_ == 0) {
    while (ring_.try_pop(r)) {
      (void)writer_.write(r.wall_time_ns, interface_, r.frame);  // failures: writer.write_errors()
      ++n;
    }
  } else {
    // Hold records for the window, then write them in time order: a frame received while the
    // loop computed is handed over after the frames the loop then sent, with an earlier time.
    while (ring_.try_pop(r)) {
      if (held_.size() == held_.capacity()) {
        write_held(held_.size() / 2);
      }
      newest_ns_ = std::max(newest_ns_, r.wall_time_ns);
      if (r.wall_time_ns < last_written_ns_) {
        ++late_records_;  // later than the window: written out of order
      }
      // Insert after every held record with a time <= its own: time order, push order among
      // equal times; no allocation (the capacity was reserved at start-up).
      const auto at = std::upper_bound(
          held_.begin(), held_.end(), r.wall_time_ns,
          [](std::int64_t t, const FrameLogRecord& h) { return t < h.wall_time_ns; });
      held_.insert(at, r);
      ++n;
    }
    std::size_t due = 0;
    while (due < held_.size() && held_[due].wall_time_ns <= newest_ns_ - reorder_window_ns_) {
      ++due;
    }
    write_held(due);
  }
  if (n > 0) {
    if (flush) {
      (void)writer_.flush();
    }
    drained_.fetch_add(n, std::memory_order_relaxed);
  }
  return n;
}

void FrameLog::finish() {
  (void)drain(false);
  write_held(held_.size());
  (void)writer_.flush();
}

LoggingCanBus::LoggingCanBus(CanBus& inner, FrameLog& log, std::int64_t epoch_ns, TxStamp tx_stamp)
    : inner_(inner), log_(&log), epoch_ns_(epoch_ns), tx_stamp_(tx_stamp), synchronous_(false) {}

LoggingCanBus::LoggingCanBus(CanBus& inner, CandumpWriter& writer, std::string interface,
                             std::int64_t epoch_ns)
    : inner_(inner),
      own_log_(std::make_unique<FrameLog>(writer, std::move(interface))),
      log_(own_log_.get()),
      epoch_ns_(epoch_ns),
      tx_stamp_(TxStamp::kBusTime),
      synchronous_(true) {}

void LoggingCanBus::record(const CanFrame& frame, std::int64_t wall_time_ns,
                           FrameDirection direction) {
  FrameLogRecord r;
  r.wall_time_ns = wall_time_ns;
  r.frame = frame;
  r.direction = direction;
  (void)log_->push(r);  // a full ring counts the drop; the frame itself is not held back
  if (synchronous_) {
    (void)log_->drain(false);  // the caller flushes the writer (at the end of a run)
  }
}

SendResult LoggingCanBus::send(const CanFrame& frame) {
  const SendResult r = inner_.send(frame);
  if (r == SendResult::kSent) {
    const std::int64_t t = tx_stamp_ == TxStamp::kClock ? monotonic_ns() : now_ns_;
    record(frame, epoch_ns_ + t, FrameDirection::kSent);
  }
  return r;
}

bool LoggingCanBus::receive(RxFrame& out) {
  if (!inner_.receive(out)) {
    return false;
  }
  // With TxStamp::kClock the sent frames are stamped epoch + CLOCK_MONOTONIC: the received ones
  // go on the same clock (timestamp_ns is the kernel time converted to CLOCK_MONOTONIC), not on
  // CLOCK_REALTIME, which NTP slews away from it during a run.
  const std::int64_t wall = tx_stamp_ == TxStamp::kClock || out.wall_time_ns == 0
                                ? epoch_ns_ + out.timestamp_ns
                                : out.wall_time_ns;
  record(out.frame, wall, FrameDirection::kReceived);
  return true;
}

}  // namespace auv::hal
