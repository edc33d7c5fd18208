// The exit codes every tool of the project honours, and the one command-line parse wrapper that
// gives them for CLI11 (auv-fw, auv-sim, auv-can-decode, auv-can-traffic, auv-protocol-dump,
// auv-topside; docs/hal.md, "Exit codes"):
//   0  done (also after --help)
//   1  run-time failure: a CAN interface that cannot be opened, a write error, an internal error
//   2  bad input: a command-line error, a bad config, scenario or node config, an unreadable,
//      missing or malformed input file
// CLI11_PARSE returns CLI11's own codes (105, 106, 109, ...); use parse_command_line() instead.
// Header-only and for the tools only: it needs CLI11 and exceptions (auv_hal is built without).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

namespace auv::hal {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitBadInput = 2;
/// parse_command_line(): the program should go on.
inline constexpr int kContinue = -1;

/// Parses argv into `app` (running any subcommand callbacks). Returns kContinue when the program
/// should go on; otherwise the exit code: kExitOk after --help / --help-all was printed,
/// kExitBadInput after a parse or validation error was printed (CLI11's message and "Run with
/// --help for more information"), kExitFailure after an exception escaped a callback (its
/// what() is printed, e.g. std::bad_alloc).
inline int parse_command_line(CLI::App& app, int argc, const char* const* argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    (void)app.exit(e);
    return kExitOk;
  } catch (const CLI::ParseError& e) {
    (void)app.exit(e);
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: internal error: %s\n", app.get_name().c_str(), e.what());
    return kExitFailure;
  }
  return kContinue;
}

}  // namespace auv::hal
