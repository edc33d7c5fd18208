#include "auv/hal/candump_log.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <utility>

#include "auv/hal/clock.hpp"
#include "auv/hal/text_codec.hpp"

namespace auv::hal {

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
    if (trim(line_).empty()) {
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
