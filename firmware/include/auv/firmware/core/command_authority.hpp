// Command authority: who may change the vehicle's mode, and how (docs/protocol.md, "Command
// authority", states the protocol and its threat model).
//
//   - Arming is a two-frame handshake: Command arm (a request) is answered by a CommandReply with
//     outcome "challenge", a fresh 24-bit nonce and its validity; only a Command arm_confirm that
//     carries that nonce (plain mode) or a MAC over it (authenticated mode) within the validity
//     arms. The nonce is single-use: any confirm spends it, a refused one too (another nonce,
//     stale freshness, after the validity); a refused arm request and a new time base close an
//     open challenge; a confirm without an open challenge is refused. Each case is counted.
//   - Disarm and hold are the safe direction: always honoured (also when their MAC or freshness
//     fails in authenticated mode; counted as safe_unauthenticated). A disarm cancels an open
//     challenge.
//   - Authenticated mode (a key in [authority] mac_key): every Command carries a 24-bit MAC over
//     its fields and a freshness value (firmware time, ms; the low 12 bits travel), which must be
//     within freshness_window_ms of the firmware's time and greater than the last accepted one;
//     every Sync must be followed by a SyncAuth frame with its MAC, and its sim_time must increase.
//
// Nonces come from a splitmix64 generator seeded once at construction: from the OS (getrandom)
// unless the config fixes a seed (bench replay only: a fixed seed makes the challenge, and so a
// recorded handshake, replayable).
//
// Real-time safety: after construction every member is allocation-free, exception-free, O(1).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "auv/hal/time.hpp"
#include "auv/protocol/authority.hpp"
#include "auv/protocol/messages.hpp"

namespace auv::firmware {

using hal::TimeNs;

struct AuthorityConfig {
  /// 0: seed the nonce generator from the OS at start-up; else this fixed seed (bench replay).
  std::uint64_t nonce_seed = 0;
  /// An arm confirm must arrive within this long after its challenge (firmware time).
  double challenge_validity_ms = 1000.0;
  /// Authenticated mode: a 128-bit key (config: 32 hex digits); plain mode when false.
  bool authenticated = false;
  proto::auth::Key key{};
  /// Authenticated Commands: |freshness - firmware time| at most this.
  double freshness_window_ms = 1000.0;
};

/// How the nonce generator was seeded.
enum class SeedSource : std::uint8_t { kFixed = 0, kOs, kClockFallback };
std::string_view to_string(SeedSource s);

struct AuthorityCounters {
  /// Every Command processed, by the outcome its CommandReply reported.
  std::array<std::uint64_t, proto::kCommandOutcomeCount> outcomes{};
  std::uint64_t duplicates = 0;            ///< Command frames refused as a repeated counter
  std::uint64_t disarms_honoured = 0;      ///< disarm commands applied
  std::uint64_t holds_honoured = 0;        ///< hold commands handed to the mode manager
  std::uint64_t safe_unauthenticated = 0;  ///< disarm/hold honoured despite a bad MAC/freshness
  std::uint64_t challenges_issued = 0;
  std::uint64_t challenges_superseded = 0;  ///< an open challenge replaced by a new arm request
  /// Open challenges closed without arming: a refused confirm (wrong nonce, stale freshness),
  /// a refused arm request, a new time base.
  std::uint64_t challenges_cancelled = 0;
  std::uint64_t replies_suppressed = 0;  ///< CommandReply frames over the per-step limit
  std::uint64_t sync_authenticated = 0;  ///< Syncs released by a valid SyncAuth
  std::uint64_t sync_bad_mac = 0;        ///< SyncAuth not matching the Sync before it
  std::uint64_t sync_stale = 0;          ///< authenticated Sync whose sim_time did not increase
  std::uint64_t sync_unauthenticated =
      0;  ///< Sync not followed by its SyncAuth (or SyncAuth alone)
};

/// What the loop does with one Command after the authority's checks.
enum class Admission : std::uint8_t {
  kRefuse,      ///< reply with the outcome, change nothing
  kArmRequest,  ///< check the arm preconditions, then open_challenge()
  kApply,       ///< apply the command (an admitted arm_confirm applies as arm)
};

struct AdmitResult {
  Admission action = Admission::kRefuse;
  proto::CommandOutcome outcome = proto::CommandOutcome::kAccepted;  ///< kRefuse only
};

class CommandAuthority {
 public:
  /// Start-up: seeds the generator (the OS call when cfg.nonce_seed is 0).
  explicit CommandAuthority(const AuthorityConfig& cfg);

  bool authenticated() const { return cfg_.authenticated; }

  /// MAC, freshness and handshake checks of one Command at firmware time now_ns. Consumes or
  /// cancels the open challenge as the rules say; counts the safe commands it lets through.
  AdmitResult admit(const proto::Command& cmd, TimeNs now_ns);
  /// Opens a new challenge (replacing an open one) and returns its nonce.
  std::uint32_t open_challenge(TimeNs now_ns);
  bool challenge_open() const { return challenge_open_; }
  /// Closes an open challenge (counted in challenges_cancelled): a refused arm request, a new
  /// time base (a challenge's validity is a span of the time line it was issued on).
  void cancel_challenge();
  std::uint16_t validity_ms() const;

  /// Accounting of one processed Command (every Command the loop answered).
  void record(proto::CommandOutcome outcome);
  void count_duplicate() { ++counters_.duplicates; }
  void count_disarm() { ++counters_.disarms_honoured; }
  void count_hold() { ++counters_.holds_honoured; }
  /// Per-step limit on CommandReply frames: true when one more may be sent at now_ns.
  bool reply_allowed(TimeNs now_ns);

  /// Authenticated mode: a Sync waits here for its SyncAuth. Up to kSyncCandidates unverified
  /// Syncs wait side by side, so a forged or random Sync (one that only passed the CRC) never
  /// takes the genuine one's slot: the oldest candidate is dropped when a new one comes (counted
  /// in sync_unauthenticated).
  void hold_sync(const proto::Sync& sync);
  /// The candidate that `sa` authenticates, when its sim_time increased; false otherwise. A
  /// SyncAuth that verifies no candidate (bad_mac) leaves the candidates waiting: a forged
  /// SyncAuth never costs the genuine pair. A verified one releases its Sync and drops the rest.
  bool release_sync(const proto::SyncAuth& sa, proto::Sync& out);
  /// Unverified Syncs waiting side by side at most.
  static constexpr std::size_t kSyncCandidates = 4;

  const AuthorityCounters& counters() const { return counters_; }
  SeedSource seed_source() const { return seed_source_; }

  /// CommandReply frames sent per step at most (a Command flood cannot turn into a reply flood).
  static constexpr std::uint32_t kMaxRepliesPerStep = 4;

 private:
  bool mac_ok(const proto::Command& cmd, std::uint32_t freshness, std::uint32_t nonce) const;
  bool fresh(std::uint32_t freshness, std::uint32_t now_ms) const;
  /// Authenticated mode's MAC and freshness rule for `cmd` at now_ns: nullopt when it goes on
  /// (verified: its freshness becomes the last accepted one; or a safe command, counted in
  /// safe_unauthenticated), else the refusal (a refused arm_confirm spends the challenge).
  /// Always nullopt in plain mode.
  std::optional<proto::CommandOutcome> authentication_refusal(const proto::Command& cmd,
                                                              TimeNs now_ns);

  AuthorityConfig cfg_;
  SeedSource seed_source_;  ///< set while rng_ is seeded (declared first)
  proto::auth::NonceGenerator rng_;
  TimeNs validity_ns_ = 0;
  std::uint32_t window_ms_ = 0;

  bool challenge_open_ = false;
  std::uint32_t nonce_ = 0;
  TimeNs issued_ns_ = 0;
  TimeNs expires_ns_ = 0;

  bool freshness_seen_ = false;
  std::uint32_t last_freshness_ = 0;

  std::array<proto::Sync, kSyncCandidates> pending_syncs_{};
  std::size_t pending_count_ = 0;  ///< candidates in pending_syncs_, oldest first
  bool sync_seen_ = false;
  std::uint32_t last_sync_ms_ = 0;

  TimeNs reply_step_ns_ = 0;
  std::uint32_t replies_this_step_ = 0;

  AuthorityCounters counters_{};
};

}  // namespace auv::firmware
