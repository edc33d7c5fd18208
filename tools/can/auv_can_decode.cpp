// auv-can-decode: show AUV protocol traffic as named signals with units, from a candump log
// (file or stdin) or a live SocketCAN interface, like `cantools decode`. Frames the codec refuses
// are flagged with the reason; per-reason and per-message counters are printed at the end.
//
//   auv-can-decode docs/logs/sample.log
//   candump -L vcan0 | auv-can-decode -
//   auv-can-decode --interface vcan0 --count 100
//   auv-can-decode --csv run1/traffic.log > frames.csv        (one row per frame)
//   auv-can-decode --signals run1/traffic.log > signals.csv   (time-aligned, one row per period)
//
// Table output (docs/hal.md, "Log export"): the columns are every signal of every message of the
// codec's table (proto::kMessages, which tests/protocol/check_dbc.py keeps equal to
// protocol/auv.dbc), named Message.signal, values in physical units printed with the decimals of
// the signal's factor; time_s is the log's (wall) time in seconds with 6 decimals. --csv: columns
// time_s, interface, id, message, counter, verdict ("ok" or the rejection reason), then the
// signals; a row fills only its own message's cells (and none for frames refused before their CRC
// checked out). --signals: one row every --period-s from the first frame, each cell the latest
// accepted value at or before the row's time (zero-order hold; empty until the message was first
// seen); a silence longer than
// --max-gap-s (default 60 s) is not filled: one row holds the values at its start and the rows
// go on from the next frame (a new segment; the segments and the time skipped go to stderr), so
// the rows are at most (the log's busy time) / period + 2 per segment. The counters go to stderr
// in both modes. SIGINT and SIGTERM stop the decode (the counters are still printed).
//
// Exit status (docs/hal.md, "Exit codes"), the first that applies:
//   2  bad input: a command-line error; a log that is missing, unreadable or a directory; a log
//      with any malformed line (garbage, a binary file, a truncated line), with or without
//      --fail-on-reject. Every well-formed line is still decoded and the counters printed, but a
//      log that is not entirely candump text is not a faithful record of the bus.
//   1  run-time failure: a live interface that cannot be opened, a read error part-way; or, with
//      --fail-on-reject, a frame the codec rejected (CRC, counter, ID, length, range).
//   0  the whole log (or the live capture) was read and, with --fail-on-reject, nothing rejected.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "auv/hal/candump_log.hpp"
#include "auv/hal/cli.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/socketcan_bus.hpp"
#include "auv/protocol/codec.hpp"
#include "auv/protocol/link_receiver.hpp"

namespace {
using namespace auv::hal;
using namespace auv::proto;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

int decimals_for(double factor) {
  int d = 0;
  while (d < 9 &&
         std::fabs(factor * std::pow(10.0, d) - std::round(factor * std::pow(10.0, d))) > 1e-9) {
    ++d;
  }
  return d;
}

/// One decoded signal as the table shows it: " name=value unit", the value with its factor's
/// decimals, then the value's name (a value table's entry), the set bits' names (a bit field:
/// "(none)" when none is set), "[outside min..max]" when the raw value is out of the signal's
/// range, and "(raw N)" when `show_raw`.
std::string signal_text(MessageKind kind, const SignalSpec& s, double value, std::int64_t raw,
                        bool show_raw) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), " %.*s=%.*f", static_cast<int>(s.name.size()), s.name.data(),
                decimals_for(s.factor), value);
  std::string text = buf;
  if (!s.unit.empty()) {
    text += " ";
    text += s.unit;
  }
  for (const ValueName& n : value_names(kind, s.name)) {
    if (n.raw == raw) {
      text += " (";
      text += n.name;
      text += ")";
    }
  }
  if (const auto bits = bit_names(kind, s.name); !bits.empty()) {
    std::string set;
    for (const ValueName& n : bits) {
      if (n.raw < s.length && ((raw >> n.raw) & 1) != 0) {
        set += set.empty() ? "" : ",";
        set += n.name;
      }
    }
    text += " (" + (set.empty() ? std::string("none") : set) + ")";
  }
  if (raw < raw_min(s) || raw > raw_max(s)) {
    std::snprintf(buf, sizeof(buf), " [outside %g..%g]", s.min, s.max);
    text += buf;
  }
  if (show_raw) {
    std::snprintf(buf, sizeof(buf), " (raw %lld)", static_cast<long long>(raw));
    text += buf;
  }
  return text;
}

struct Options {
  bool summary_only = false;
  bool show_raw = false;
  bool fail_on_reject = false;
};

class Decoder {
 public:
  Decoder(const Options& opt, LinkReceiverConfig cfg) : opt_(opt), cfg_(cfg) {}

  void frame(std::int64_t wall_time_ns, const std::string& interface, const CanFrame& f) {
    ++frames_;
    LinkReceiver& rx = receivers_.try_emplace(interface, cfg_).first->second;
    const AnyDecoded d = rx.accept(f, wall_time_ns);
    const ValuesDecoded v = decode_values(f);
    const std::string name = d.spec != nullptr ? std::string(d.spec->name) : std::string("?");
    if (d.ok()) {
      ++per_message_[name];
    } else {
      ++rejected_[d.reason];
    }
    if (opt_.summary_only) {
      return;
    }
    std::string line = format_candump_line(wall_time_ns, interface, f);
    line.resize(std::max<std::size_t>(line.size(), 52), ' ');
    if (!d.ok()) {
      line += "  REJECTED ";
      line += to_string(d.reason);
      line += d.spec != nullptr ? "  " + name : std::string();
      // Show the values of authentic frames refused for sequence or range.
      if (d.reason != RejectReason::kRepeatedCounter && d.reason != RejectReason::kSkippedCounter &&
          d.reason != RejectReason::kOutOfRange) {
        std::puts(line.c_str());
        return;
      }
      line += " |";
    } else {
      line += "  " + name;
    }
    char buf[96];
    std::snprintf(buf, sizeof(buf), " counter=%u", static_cast<unsigned>(v.counter));
    line += buf;
    for (std::size_t i = 0; i < d.spec->signals.size(); ++i) {
      line += signal_text(d.spec->kind, d.spec->signals[i], v.values[i], v.raw[i], opt_.show_raw);
    }
    std::puts(line.c_str());
  }

  std::uint64_t total_rejected() const {
    std::uint64_t n = 0;
    for (const auto& [reason, count] : rejected_) {
      n += count;
    }
    return n;
  }

  void summary(std::FILE* out) const {
    std::fprintf(out, "frames: %llu  accepted: %llu  rejected: %llu\n",
                 static_cast<unsigned long long>(frames_),
                 static_cast<unsigned long long>(frames_ - total_rejected()),
                 static_cast<unsigned long long>(total_rejected()));
    std::fputs("rejected by reason:", out);
    for (std::size_t r = 1; r < kRejectReasonCount; ++r) {
      const auto reason = static_cast<RejectReason>(r);
      const auto it = rejected_.find(reason);
      std::fprintf(out, " %.*s=%llu", static_cast<int>(to_string(reason).size()),
                   to_string(reason).data(),
                   static_cast<unsigned long long>(it == rejected_.end() ? 0 : it->second));
    }
    std::fputs("\naccepted by message:", out);
    for (const auto& [name, count] : per_message_) {
      std::fprintf(out, " %s=%llu", name.c_str(), static_cast<unsigned long long>(count));
    }
    std::fputs("\n", out);
  }

 private:
  Options opt_;
  LinkReceiverConfig cfg_;
  std::map<std::string, LinkReceiver> receivers_;
  std::map<RejectReason, std::uint64_t> rejected_;
  std::map<std::string, std::uint64_t> per_message_;
  std::uint64_t frames_ = 0;
};

/// Every signal column of the protocol, in table order.
struct Column {
  std::size_t message;  ///< index into kMessages
  std::size_t signal;   ///< index into its signals
};
std::vector<Column> all_columns() {
  std::vector<Column> cols;
  for (std::size_t m = 0; m < kMessages.size(); ++m) {
    for (std::size_t i = 0; i < kMessages[m].signals.size(); ++i) {
      cols.push_back({m, i});
    }
  }
  return cols;
}
std::string column_header(const std::vector<Column>& cols) {
  std::string h;
  for (const Column& c : cols) {
    h += ",";
    h += kMessages[c.message].name;
    h += ".";
    h += kMessages[c.message].signals[c.signal].name;
  }
  return h;
}
std::string format_value(const SignalSpec& s, double v) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals_for(s.factor), v);
  return buf;
}
std::string format_time(std::int64_t wall_time_ns) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%lld.%06lld",
                static_cast<long long>(wall_time_ns / 1'000'000'000),
                static_cast<long long>((wall_time_ns % 1'000'000'000) / 1000));
  return buf;
}

/// --csv: one row per frame.
class FrameCsv {
 public:
  explicit FrameCsv(LinkReceiverConfig cfg) : cfg_(cfg), cols_(all_columns()) {
    std::printf("time_s,interface,id,message,counter,verdict%s\n", column_header(cols_).c_str());
  }
  void frame(std::int64_t wall_time_ns, const std::string& interface, const CanFrame& f) {
    LinkReceiver& rx = receivers_.try_emplace(interface, cfg_).first->second;
    const AnyDecoded d = rx.accept(f, wall_time_ns);
    const ValuesDecoded v = decode_values(f);
    char id[16];
    std::snprintf(id, sizeof(id), "%03X", static_cast<unsigned>(f.id));
    const bool values_known = d.ok() || d.reason == RejectReason::kRepeatedCounter ||
                              d.reason == RejectReason::kSkippedCounter ||
                              d.reason == RejectReason::kOutOfRange;
    std::string row = format_time(wall_time_ns) + "," + interface + "," + id + "," +
                      (d.spec != nullptr ? std::string(d.spec->name) : std::string()) + "," +
                      (values_known ? std::to_string(v.counter) : std::string()) + "," +
                      (d.ok() ? std::string("ok") : std::string(to_string(d.reason)));
    for (const Column& c : cols_) {
      row += ",";
      if (values_known && d.spec == &kMessages[c.message]) {
        row += format_value(d.spec->signals[c.signal], v.values[c.signal]);
      }
    }
    std::puts(row.c_str());
    ++rows_;
    if (!d.ok()) {
      ++rejected_;
    }
  }
  std::uint64_t rows() const { return rows_; }
  std::uint64_t rejected() const { return rejected_; }

 private:
  LinkReceiverConfig cfg_;
  std::vector<Column> cols_;
  std::map<std::string, LinkReceiver> receivers_;
  std::uint64_t rows_ = 0;
  std::uint64_t rejected_ = 0;
};

/// --signals: time-aligned rows every period, latest accepted value held.
class SignalTable {
 public:
  SignalTable(LinkReceiverConfig cfg, std::int64_t period_ns, std::int64_t max_gap_ns)
      : cfg_(cfg),
        period_ns_(period_ns),
        max_gap_ns_(max_gap_ns),
        cols_(all_columns()),
        latest_(cols_.size()),
        first_col_(kMessages.size(), 0) {
    for (std::size_t k = cols_.size(); k-- > 0;) {
      first_col_[cols_[k].message] = k;
    }
    std::printf("time_s%s\n", column_header(cols_).c_str());
  }
  void frame(std::int64_t wall_time_ns, const std::string& interface, const CanFrame& f) {
    if (!started_) {
      started_ = true;
      next_row_ns_ = wall_time_ns;
    }
    last_frame_ns_ = std::max(last_frame_ns_, wall_time_ns);
    // A silence longer than --max-gap-s is not filled: one row at its start holds the values,
    // and the next segment starts at this frame (counted, reported on stderr).
    if (wall_time_ns > next_row_ns_ &&
        static_cast<std::uint64_t>(wall_time_ns) - static_cast<std::uint64_t>(next_row_ns_) >
            static_cast<std::uint64_t>(max_gap_ns_)) {
      emit();
      ++gaps_;
      gap_ns_ += static_cast<double>(static_cast<std::uint64_t>(wall_time_ns) -
                                     static_cast<std::uint64_t>(next_row_ns_));
      next_row_ns_ = wall_time_ns;
    }
    // Rows strictly before this frame's time hold the values seen so far (at most
    // max_gap / period of them; the loop also ends on SIGINT/SIGTERM and at the end of time).
    while (next_row_ns_ < wall_time_ns && g_stop == 0 && !ended_) {
      emit();
    }
    LinkReceiver& rx = receivers_.try_emplace(interface, cfg_).first->second;
    const AnyDecoded d = rx.accept(f, wall_time_ns);
    if (!d.ok()) {
      ++rejected_;
      return;
    }
    const ValuesDecoded v = decode_values(f);
    const auto m = static_cast<std::size_t>(d.spec - kMessages.data());
    for (std::size_t i = 0; i < d.spec->signals.size(); ++i) {
      latest_[first_col_[m] + i] = format_value(d.spec->signals[i], v.values[i]);
    }
  }
  /// The row at the last frame's time (so the table ends with every value seen).
  void finish() {
    if (started_ && ended_) {
      next_row_ns_ = last_frame_ns_;  // the time scale ended: the last row at the last frame
      ended_ = false;
    }
    if (started_) {
      emit();
    }
  }
  std::uint64_t rows() const { return rows_; }
  /// Silences longer than the gap limit (each starts a new segment), and their total length.
  std::uint64_t gaps() const { return gaps_; }
  double gap_s() const { return gap_ns_ * 1e-9; }
  std::uint64_t rejected() const { return rejected_; }

 private:
  void emit() {
    std::string row = format_time(next_row_ns_);
    for (const std::string& cell : latest_) {
      row += ",";
      row += cell;
    }
    std::puts(row.c_str());
    ++rows_;
    if (next_row_ns_ > std::numeric_limits<std::int64_t>::max() - period_ns_) {
      ended_ = true;  // the next row's time is past the end of the time scale: no more rows
      return;
    }
    next_row_ns_ += period_ns_;
  }
  LinkReceiverConfig cfg_;
  std::int64_t period_ns_;
  std::int64_t max_gap_ns_;
  bool ended_ = false;
  std::int64_t last_frame_ns_ = std::numeric_limits<std::int64_t>::min();
  std::uint64_t gaps_ = 0;
  double gap_ns_ = 0.0;
  std::vector<Column> cols_;
  std::vector<std::string> latest_;
  std::vector<std::size_t> first_col_;
  std::map<std::string, LinkReceiver> receivers_;
  bool started_ = false;
  std::int64_t next_row_ns_ = 0;
  std::uint64_t rows_ = 0;
  std::uint64_t rejected_ = 0;
};

struct DecodeArgs {
  std::string log_path;
  std::string interface;
  std::uint64_t max_frames = 0;
  double duration_s = 0.0;
  int max_delta = 1;
  bool no_counter_check = false;
  Options opt;
  bool csv = false;
  bool signals = false;
  double period_s = 0.05;
  double max_gap_s = 60.0;
};

/// The command line into `a`; kContinue, or the exit code (--help 0, a usage error 2).
int parse_args(int argc, char** argv, DecodeArgs& a) {
  CLI::App app{"Decode AUV CAN protocol frames (candump log or live SocketCAN) into named signals"};
  app.add_option("log", a.log_path, "candump log file (candump -l/-L format); '-' for stdin");
  app.add_option("-i,--interface", a.interface, "decode live from this SocketCAN interface");
  app.add_option("-n,--count", a.max_frames, "stop after this many frames (0 = no limit)");
  app.add_option("-t,--duration-s", a.duration_s,
                 "live: stop after this many seconds (0 = until ^C)")
      ->check(CLI::Range(0.0, 1e7));
  app.add_option("--max-counter-delta", a.max_delta, "largest accepted counter step (1..15)")
      ->check(CLI::Range(1, 15));
  app.add_flag("--no-counter-check", a.no_counter_check, "do not check rolling counters");
  app.add_flag("-s,--summary-only", a.opt.summary_only, "print only the counters at the end");
  app.add_flag("--raw", a.opt.show_raw, "also print raw signal values");
  app.add_flag("--fail-on-reject", a.opt.fail_on_reject, "exit 1 if any frame was rejected");
  CLI::Option* csv_opt = app.add_flag(
      "--csv", a.csv, "CSV, one row per frame: time, message, counter, verdict, every signal");
  app.add_flag("--signals", a.signals,
               "CSV, time-aligned: one row every --period-s, latest value of every signal")
      ->excludes(csv_opt);
  app.add_option("--period-s", a.period_s, "--signals: row period, 0.001 to 3600 s")
      ->check(CLI::Range(1e-3, 3600.0))
      ->capture_default_str();
  app.add_option("--max-gap-s", a.max_gap_s,
                 "--signals: a silence longer than this starts a new segment instead of being "
                 "filled with rows (0.001 to 86400 s; at least --period-s)")
      ->check(CLI::Range(1e-3, 86400.0))
      ->capture_default_str();
  if (const int rc = parse_command_line(app, argc, argv); rc != kContinue) {
    return rc;
  }
  if (a.log_path.empty() == a.interface.empty()) {
    std::fputs("auv-can-decode: give either a log file or --interface (see --help)\n", stderr);
    return kExitBadInput;
  }
  return kContinue;
}

/// How an input ended: `opened` false when it could not be opened (exit `status` at once), else
/// kExitOk, kExitBadInput for a malformed log or kExitFailure for a read error.
struct InputEnd {
  bool opened = true;
  int status = kExitOk;
};

/// Every record of the log (or stdin) into `sink`, counted in `n`.
template <typename Sink>
InputEnd decode_log(const DecodeArgs& a, const Sink& sink, std::uint64_t& n) {
  CandumpReader reader;
  std::string error;
  if (a.log_path == "-") {
    reader.attach(stdin);
  } else if (!reader.open(a.log_path, error)) {
    std::fprintf(stderr, "auv-can-decode: %s\n", error.c_str());
    return {false, kExitBadInput};
  }
  CandumpRecord rec;
  while (g_stop == 0 && (a.max_frames == 0 || n < a.max_frames) && reader.next(rec)) {
    sink(rec.wall_time_ns, rec.interface, rec.frame);
    ++n;
  }
  int status = kExitOk;
  const char* name = a.log_path == "-" ? "stdin" : a.log_path.c_str();
  if (!reader.read_error().empty()) {
    std::fprintf(stderr, "auv-can-decode: %s: read error after line %llu: %s\n", name,
                 static_cast<unsigned long long>(reader.line_number()),
                 reader.read_error().c_str());
    status = reader.line_number() == 0 ? kExitBadInput : kExitFailure;
  }
  if (reader.bad_lines() != 0) {
    std::fprintf(stderr,
                 "auv-can-decode: %s: %llu of %llu lines are not candump log lines, skipped "
                 "(last: %s): exit 2\n",
                 name, static_cast<unsigned long long>(reader.bad_lines()),
                 static_cast<unsigned long long>(reader.line_number()),
                 reader.last_error().c_str());
    status = kExitBadInput;
  }
  return {true, status};
}

/// Live frames of the interface into `sink` until a signal, -n or -t; the bus's counters at the
/// end.
template <typename Sink>
InputEnd decode_live(const DecodeArgs& a, const Sink& sink, std::uint64_t& n) {
  SocketCanBus bus;
  SocketCanConfig cfg;
  cfg.interface = a.interface;
  std::string error;
  if (!bus.open(cfg, error)) {
    std::fprintf(stderr, "auv-can-decode: interface %s: %s\n", a.interface.c_str(), error.c_str());
    return {false, kExitFailure};
  }
  const std::int64_t end_ns =
      a.duration_s > 0.0 ? monotonic_ns() + static_cast<std::int64_t>(a.duration_s * 1e9) : 0;
  while (g_stop == 0 && (a.max_frames == 0 || n < a.max_frames) &&
         (end_ns == 0 || monotonic_ns() < end_ns)) {
    RxFrame rx;
    if (!bus.receive(rx)) {
      bus.wait_readable(100);
      continue;
    }
    sink(rx.wall_time_ns, a.interface, rx.frame);
    ++n;
  }
  const BusStats st = bus.stats();
  std::fprintf(a.csv || a.signals ? stderr : stdout,
               "bus %s: rx_frames=%llu rx_drops=%llu rx_errors=%llu error_frames=%llu "
               "bus_off_events=%llu\n",
               a.interface.c_str(), static_cast<unsigned long long>(st.rx_frames),
               static_cast<unsigned long long>(st.rx_drops),
               static_cast<unsigned long long>(st.rx_errors),
               static_cast<unsigned long long>(st.error_frames),
               static_cast<unsigned long long>(st.bus_off_events));
  return {};
}

}  // namespace

// A function-try-block: an exception escaping the tool (std::bad_alloc, ...) exits 1 with a
// message, as auv::hal::parse_command_line() does for one escaping a subcommand (hal/cli.hpp).
int main(int argc, char** argv) try {
  DecodeArgs a;
  if (const int rc = parse_args(argc, argv, a); rc != kContinue) {
    return rc;
  }
  const Options& opt = a.opt;
  // The firmware's rules, the topside session start included (a new console's first frame after a
  // silence starts a new sequence: docs/protocol.md, "End-to-end protection").
  const LinkReceiverConfig rx_cfg{static_cast<std::uint8_t>(a.max_delta), !a.no_counter_check,
                                  true};
  Decoder decoder(
      opt.summary_only || a.csv || a.signals ? Options{true, false, opt.fail_on_reject} : opt,
      rx_cfg);
  std::optional<FrameCsv> frame_csv;
  std::optional<SignalTable> signal_table;
  if (a.csv) {
    frame_csv.emplace(rx_cfg);
  } else if (a.signals) {
    signal_table.emplace(rx_cfg, static_cast<std::int64_t>(a.period_s * 1e9),
                         static_cast<std::int64_t>(std::max(a.max_gap_s, a.period_s) * 1e9));
  }
  const auto sink = [&](std::int64_t wall_time_ns, const std::string& iface, const CanFrame& f) {
    decoder.frame(wall_time_ns, iface, f);
    if (frame_csv) {
      frame_csv->frame(wall_time_ns, iface, f);
    } else if (signal_table) {
      signal_table->frame(wall_time_ns, iface, f);
    }
  };
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::uint64_t n = 0;
  const InputEnd input = !a.log_path.empty() ? decode_log(a, sink, n) : decode_live(a, sink, n);
  if (!input.opened) {
    return input.status;
  }
  if (signal_table) {
    signal_table->finish();
    std::fprintf(
        stderr, "signals: rows %llu segments %llu (silences over --max-gap-s not filled: %.3f s)\n",
        static_cast<unsigned long long>(signal_table->rows()),
        static_cast<unsigned long long>(signal_table->gaps()) + 1ULL, signal_table->gap_s());
  }
  std::fflush(stdout);
  if (g_stop != 0) {
    std::fputs("auv-can-decode: stopped by a signal; counters so far:\n", stderr);
  }
  decoder.summary(a.csv || a.signals ? stderr : stdout);
  if (input.status != kExitOk) {
    return input.status;
  }
  return opt.fail_on_reject && decoder.total_rejected() != 0 ? kExitFailure : kExitOk;
} catch (const std::exception& e) {
  std::fprintf(stderr, "auv-can-decode: internal error: %s\n", e.what());
  return auv::hal::kExitFailure;
} catch (...) {
  std::fputs("auv-can-decode: internal error: unknown exception\n", stderr);
  return auv::hal::kExitFailure;
}
