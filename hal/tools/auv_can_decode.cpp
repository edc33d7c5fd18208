// auv-can-decode: show AUV protocol traffic as named signals with units, from a candump log
// (file or stdin) or a live SocketCAN interface, like `cantools decode`. Frames the codec refuses
// are flagged with the reason; per-reason and per-message counters are printed at the end.
//
//   auv-can-decode docs/logs/sample.log
//   candump -L vcan0 | auv-can-decode -
//   auv-can-decode --interface vcan0 --count 100
//
// Exit status: 0 done, 1 rejected frames seen with --fail-on-reject, 2 usage or I/O error.
#include <CLI/CLI.hpp>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <map>
#include <string>

#include "auv/hal/candump_log.hpp"
#include "auv/hal/clock.hpp"
#include "auv/hal/link_receiver.hpp"
#include "auv/hal/protocol.hpp"
#include "auv/hal/socketcan_bus.hpp"

namespace {
using namespace auv::hal;
using namespace auv::hal::proto;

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
    const AnyDecoded d = rx.accept(f);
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
      const SignalSpec& s = d.spec->signals[i];
      std::snprintf(buf, sizeof(buf), " %.*s=%.*f", static_cast<int>(s.name.size()), s.name.data(),
                    decimals_for(s.factor), v.values[i]);
      line += buf;
      if (!s.unit.empty()) {
        line += " ";
        line += s.unit;
      }
      for (const ValueName& n : value_names(d.spec->kind, s.name)) {
        if (n.raw == v.raw[i]) {
          line += " (";
          line += n.name;
          line += ")";
        }
      }
      if (v.raw[i] < raw_min(s) || v.raw[i] > raw_max(s)) {
        line += " [outside ";
        std::snprintf(buf, sizeof(buf), "%g..%g", s.min, s.max);
        line += buf;
        line += "]";
      }
      if (opt_.show_raw) {
        std::snprintf(buf, sizeof(buf), " (raw %lld)", static_cast<long long>(v.raw[i]));
        line += buf;
      }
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
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Decode AUV CAN protocol frames (candump log or live SocketCAN) into named signals"};
  std::string log_path;
  std::string interface;
  std::uint64_t max_frames = 0;
  double duration_s = 0.0;
  int max_delta = 1;
  bool no_counter_check = false;
  Options opt;
  app.add_option("log", log_path, "candump log file (candump -l/-L format); '-' for stdin");
  app.add_option("-i,--interface", interface, "decode live from this SocketCAN interface");
  app.add_option("-n,--count", max_frames, "stop after this many frames (0 = no limit)");
  app.add_option("-t,--duration-s", duration_s, "live: stop after this many seconds (0 = until ^C)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-counter-delta", max_delta, "largest accepted counter step (1..15)")
      ->check(CLI::Range(1, 15));
  app.add_flag("--no-counter-check", no_counter_check, "do not check rolling counters");
  app.add_flag("-s,--summary-only", opt.summary_only, "print only the counters at the end");
  app.add_flag("--raw", opt.show_raw, "also print raw signal values");
  app.add_flag("--fail-on-reject", opt.fail_on_reject, "exit 1 if any frame was rejected");
  CLI11_PARSE(app, argc, argv);
  if (log_path.empty() == interface.empty()) {
    std::fputs("auv-can-decode: give either a log file or --interface (see --help)\n", stderr);
    return 2;
  }

  Decoder decoder(opt, LinkReceiverConfig{static_cast<std::uint8_t>(max_delta), !no_counter_check});
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::uint64_t n = 0;
  if (!log_path.empty()) {
    CandumpReader reader;
    std::string error;
    if (log_path == "-") {
      reader.attach(stdin);
    } else if (!reader.open(log_path, error)) {
      std::fprintf(stderr, "auv-can-decode: %s\n", error.c_str());
      return 2;
    }
    CandumpRecord rec;
    while (g_stop == 0 && (max_frames == 0 || n < max_frames) && reader.next(rec)) {
      decoder.frame(rec.wall_time_ns, rec.interface, rec.frame);
      ++n;
    }
    if (reader.bad_lines() != 0) {
      std::fprintf(stderr, "auv-can-decode: %llu malformed log lines skipped (last: %s)\n",
                   static_cast<unsigned long long>(reader.bad_lines()),
                   reader.last_error().c_str());
    }
  } else {
    SocketCanBus bus;
    SocketCanConfig cfg;
    cfg.interface = interface;
    std::string error;
    if (!bus.open(cfg, error)) {
      std::fprintf(stderr, "auv-can-decode: %s\n", error.c_str());
      return 2;
    }
    const std::int64_t end_ns =
        duration_s > 0.0 ? monotonic_ns() + static_cast<std::int64_t>(duration_s * 1e9) : 0;
    while (g_stop == 0 && (max_frames == 0 || n < max_frames) &&
           (end_ns == 0 || monotonic_ns() < end_ns)) {
      RxFrame rx;
      if (!bus.receive(rx)) {
        bus.wait_readable(100);
        continue;
      }
      decoder.frame(rx.wall_time_ns, interface, rx.frame);
      ++n;
    }
    const BusStats st = bus.stats();
    std::fprintf(stdout,
                 "bus %s: rx_frames=%llu rx_drops=%llu rx_errors=%llu error_frames=%llu "
                 "bus_off_events=%llu\n",
                 interface.c_str(), static_cast<unsigned long long>(st.rx_frames),
                 static_cast<unsigned long long>(st.rx_drops),
                 static_cast<unsigned long long>(st.rx_errors),
                 static_cast<unsigned long long>(st.error_frames),
                 static_cast<unsigned long long>(st.bus_off_events));
  }
  std::fflush(stdout);
  decoder.summary(stdout);
  return opt.fail_on_reject && decoder.total_rejected() != 0 ? 1 : 0;
}
