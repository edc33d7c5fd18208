// A stop request from the operator: SIGINT (Ctrl-C) and SIGTERM (systemd, kill) set a flag that a
// run loop polls, so the loop ends at a step boundary and its caller still writes its results.
// The only signal handling of the project's long-running host tools that have a summary to write
// (the `auv-sim can --bench` plant); hal/ is the only layer that calls the OS.
#pragma once

namespace auv::hal {

/// Installs the handler for SIGINT and SIGTERM (sigaction, SA_RESTART, so a blocking read or
/// sleep is not cut short: loops poll stop_requested() between steps). Idempotent. The handler
/// only stores the signal number (async-signal-safe). A second signal of the same kind while
/// the first is pending restores the default action and re-raises it, so a stuck loop still
/// dies on the second Ctrl-C.
void install_stop_handler();

/// True once SIGINT or SIGTERM arrived after install_stop_handler(). Lock-free, real-time safe.
bool stop_requested();

/// The signal number that requested the stop (SIGINT or SIGTERM), 0 when none did.
int stop_signal();

/// Forgets a pending request (tests; a tool that handles one stop and goes on).
void clear_stop_request();

}  // namespace auv::hal
