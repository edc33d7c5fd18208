// auv-protocol-dump: print the codec's own message/signal tables, and sample frames encoded from
// typed messages, as JSON. tests/protocol/check_dbc.py compares this against protocol/auv.dbc.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "auv/hal/cli.hpp"
#include "auv/protocol/codec.hpp"
#include "auv/protocol/text_codec.hpp"

namespace {
using namespace auv::hal;
using namespace auv::proto;

/// `s` as a JSON string on stdout.
void put_string(std::string_view s) {
  std::fputs(json_string(s).c_str(), stdout);
}

void put_signal(const SignalSpec& s, MessageKind kind) {
  std::fputs("{\"name\": ", stdout);
  put_string(s.name);
  std::printf(
      ", \"start_bit\": %u, \"length\": %u, \"byte_order\": \"little_endian\", "
      "\"is_signed\": %s, \"factor\": %.17g, \"offset\": %.17g, \"min\": %.17g, "
      "\"max\": %.17g, \"unit\": ",
      static_cast<unsigned>(s.start_bit), static_cast<unsigned>(s.length),
      s.is_signed ? "true" : "false", s.factor, s.offset, s.min, s.max);
  put_string(s.unit);
  std::fputs(", \"comment\": ", stdout);
  put_string(s.comment);
  std::fputs(", \"values\": {", stdout);
  const auto names = value_names(kind, s.name);
  for (std::size_t i = 0; i < names.size(); ++i) {
    std::printf("%s\"%lld\": ", i != 0 ? ", " : "", static_cast<long long>(names[i].raw));
    put_string(names[i].name);
  }
  std::fputs("}}", stdout);
}

// Sample values across each signal's range: its minimum, its maximum, and an interior point.
SignalValues sample_values(const MessageSpec& spec, int which) {
  SignalValues v{};
  for (std::size_t i = 0; i < spec.signals.size(); ++i) {
    const SignalSpec& s = spec.signals[i];
    const double frac = which == 0 ? 0.0 : (which == 1 ? 1.0 : 0.3 + 0.1 * static_cast<double>(i));
    v[i] = s.min + (s.max - s.min) * frac;
  }
  return v;
}

// Encode through the typed message (exercises MessageTraits both ways), then decode.
Encoded encode_typed(const MessageSpec& spec, const SignalValues& values, std::uint8_t counter) {
  const AnyMessage msg = make_message(spec, values);
  return std::visit(
      [&](const auto& m) -> Encoded {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, std::monostate>) {
          return {};
        } else {
          return encode(m, counter);
        }
      },
      msg);
}
/// One entry of "messages": the message's name, ID, DLC, data ID, cycle time, sender, comment
/// and its signals (put_signal()), one a line; no line end after its closing brace.
void put_message(const MessageSpec& spec) {
  std::fputs("    {\"name\": ", stdout);
  put_string(spec.name);
  std::printf(", \"id\": %u, \"dlc\": %u, \"data_id\": %u, \"cycle_time_ms\": %u, \"sender\": ",
              static_cast<unsigned>(spec.id), static_cast<unsigned>(kFrameLength),
              static_cast<unsigned>(data_id(spec)), static_cast<unsigned>(spec.cycle_time_ms));
  put_string(spec.sender);
  std::fputs(", \"comment\": ", stdout);
  put_string(spec.comment);
  std::fputs(", \"signals\": [\n", stdout);
  for (std::size_t i = 0; i < spec.signals.size(); ++i) {
    std::fputs("      ", stdout);
    put_signal(spec.signals[i], spec.kind);
    std::fputs(i + 1 < spec.signals.size() ? ",\n" : "\n", stdout);
  }
  std::fputs("    ]}", stdout);
}

/// The three entries of "samples" for `spec` (sample_values() 0, 1, 2, encoded with counters
/// 0, 7, 14 plus the instance): the frame's bytes and its decoded values. `first`: no entry was
/// printed yet (no comma before this one); cleared once one is. false, with the reason on
/// stderr, when a sample does not encode or decode cleanly (nothing more is printed then).
bool put_samples(const MessageSpec& spec, bool& first) {
  for (int which = 0; which < 3; ++which) {
    const auto counter = static_cast<std::uint8_t>(which * 7 + spec.instance);
    const Encoded e = encode_typed(spec, sample_values(spec, which), counter);
    const ValuesDecoded d = decode_values(e.frame);
    if (e.status != EncodeStatus::kOk || d.reason != RejectReason::kNone) {
      std::fprintf(stderr, "sample %.*s/%d does not round-trip (encode %d, decode %.*s)\n",
                   static_cast<int>(spec.name.size()), spec.name.data(), which,
                   static_cast<int>(e.status), static_cast<int>(to_string(d.reason).size()),
                   to_string(d.reason).data());
      return false;
    }
    std::fputs(first ? "\n    {\"message\": " : ",\n    {\"message\": ", stdout);
    put_string(spec.name);
    std::printf(", \"id\": %u, \"data\": \"", static_cast<unsigned>(e.frame.id));
    for (std::size_t i = 0; i < e.frame.len; ++i) {
      std::printf("%02X", static_cast<unsigned>(e.frame.data[i]));
    }
    std::printf("\", \"values\": {\"crc\": %u, \"counter\": %u",
                static_cast<unsigned>(e.frame.data[0]), static_cast<unsigned>(d.counter));
    for (std::size_t i = 0; i < spec.signals.size(); ++i) {
      std::fputs(", ", stdout);
      put_string(spec.signals[i].name);
      std::printf(": %.17g", d.values[i]);
    }
    std::fputs("}}", stdout);
    first = false;
  }
  return true;
}
}  // namespace

// A function-try-block: an exception escaping the tool (std::bad_alloc, ...) exits 1 with a
// message, as auv::hal::parse_command_line() does for one escaping a subcommand (hal/cli.hpp).
int main(int argc, char** argv) try {
  CLI::App app{"Print the AUV CAN protocol tables and sample frames as JSON"};
  bool no_samples = false;
  app.add_flag("--no-samples", no_samples, "tables only");
  if (const int rc = auv::hal::parse_command_line(app, argc, argv); rc != auv::hal::kContinue) {
    return rc;
  }

  std::printf("{\n  \"protocol_version\": %u,\n  \"header_signals\": [",
              static_cast<unsigned>(kProtocolVersion));
  for (std::size_t i = 0; i < kHeaderSignals.size(); ++i) {
    std::fputs(i != 0 ? ", " : "", stdout);
    put_signal(kHeaderSignals[i], MessageKind::kCount);
  }
  std::fputs("],\n  \"messages\": [\n", stdout);
  for (std::size_t m = 0; m < kMessages.size(); ++m) {
    put_message(kMessages[m]);
    std::fputs(m + 1 < kMessages.size() ? ",\n" : "\n", stdout);
  }
  std::fputs("  ],\n  \"samples\": [", stdout);
  bool first = true;
  if (!no_samples) {
    for (const MessageSpec& spec : kMessages) {
      if (!put_samples(spec, first)) {
        return 1;
      }
    }
  }
  std::fputs("\n  ]\n}\n", stdout);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "auv-protocol-dump: internal error: %s\n", e.what());
  return auv::hal::kExitFailure;
} catch (...) {
  std::fputs("auv-protocol-dump: internal error: unknown exception\n", stderr);
  return auv::hal::kExitFailure;
}
