#include "auv/firmware/core/command_authority.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "auv/hal/clock.hpp"
#include "auv/hal/random.hpp"
#include "auv/protocol/codec.hpp"

namespace auv::firmware {
namespace {

namespace proto = auv::proto;
using hal::kNsPerMs;
using proto::CommandCode;
using proto::CommandOutcome;

std::uint64_t initial_seed(const AuthorityConfig& cfg, SeedSource& source) {
  if (cfg.nonce_seed != 0) {
    source = SeedSource::kFixed;
    return cfg.nonce_seed;
  }
  if (const auto r = hal::random_u64()) {
    source = SeedSource::kOs;
    return *r;
  }
  // getrandom(2) failed (a kernel without it): the clocks are a weak but non-constant seed, and
  // the summary says so.
  source = SeedSource::kClockFallback;
  return static_cast<std::uint64_t>(hal::monotonic_ns()) ^
         (static_cast<std::uint64_t>(hal::realtime_ns()) << 17U);
}

bool safe_command(CommandCode c) {
  return c == CommandCode::kDisarm || c == CommandCode::kHold;
}

}  // namespace

std::string_view to_string(SeedSource s) {
  switch (s) {
    case SeedSource::kFixed:
      return "fixed";
    case SeedSource::kOs:
      return "os";
    case SeedSource::kClockFallback:
      return "clock_fallback";
  }
  return "unknown";
}

CommandAuthority::CommandAuthority(const AuthorityConfig& cfg)
    : cfg_(cfg),
      seed_source_(SeedSource::kFixed),
      rng_(initial_seed(cfg, seed_source_)),
      validity_ns_(static_cast<TimeNs>(std::llround(cfg.challenge_validity_ms * 1e6))),
      window_ms_(static_cast<std::uint32_t>(std::llround(cfg.freshness_window_ms))) {}

std::uint16_t CommandAuthority::validity_ms() const {
  const TimeNs ms = validity_ns_ / kNsPerMs;
  return static_cast<std::uint16_t>(ms > 0xFFFF ? 0xFFFF : ms);
}

bool CommandAuthority::mac_ok(const proto::Command& cmd, std::uint32_t freshness,
                              std::uint32_t nonce) const {
  const std::uint16_t data_id = proto::data_id(*proto::find_spec(proto::MessageKind::kCommand, 0));
  const std::uint32_t mac =
      proto::auth::command_mac(cfg_.key, data_id, static_cast<std::uint8_t>(cmd.command),
                               cmd.controller, cmd.trajectory_id, freshness, nonce);
  return mac == (cmd.auth & proto::auth::kMacMask);
}

bool CommandAuthority::fresh(std::uint32_t freshness, std::uint32_t now_ms) const {
  const auto ahead = static_cast<std::int32_t>(freshness - now_ms);
  const bool in_window = (ahead < 0 ? -static_cast<std::int64_t>(ahead) : ahead) <= window_ms_;
  const bool newer = !freshness_seen_ || static_cast<std::int32_t>(freshness - last_freshness_) > 0;
  return in_window && newer;
}

std::optional<CommandOutcome> CommandAuthority::authentication_refusal(const proto::Command& cmd,
                                                                       TimeNs now_ns) {
  if (!cfg_.authenticated) {
    return std::nullopt;
  }
  const bool confirm = cmd.command == CommandCode::kArmConfirm;
  const auto now_ms = static_cast<std::uint32_t>(now_ns / kNsPerMs);
  const std::uint32_t freshness = proto::auth::nearest_freshness(now_ms, cmd.freshness);
  const bool mac = mac_ok(cmd, freshness, confirm ? nonce_ : 0U);
  const bool is_fresh = mac && fresh(freshness, now_ms);
  if (mac && is_fresh) {
    freshness_seen_ = true;
    last_freshness_ = freshness;
    return std::nullopt;
  }
  if (safe_command(cmd.command)) {
    ++counters_.safe_unauthenticated;  // the safe direction is honoured regardless
    return std::nullopt;
  }
  if (!mac && confirm) {
    cancel_challenge();  // a wrong confirm (wrong nonce or key) cancels the challenge
    return CommandOutcome::kWrongNonce;
  }
  if (confirm) {
    cancel_challenge();  // single use: a stale confirm spends the challenge too
  }
  return mac ? CommandOutcome::kStaleFreshness : CommandOutcome::kBadMac;
}

AdmitResult CommandAuthority::admit(const proto::Command& cmd, TimeNs now_ns) {
  AdmitResult r;
  const bool confirm = cmd.command == CommandCode::kArmConfirm;
  if (confirm && !challenge_open_) {
    r.outcome = CommandOutcome::kNoChallenge;  // nothing to confirm (nor a nonce to check a MAC)
    return r;
  }
  if (const std::optional<CommandOutcome> refused = authentication_refusal(cmd, now_ns)) {
    r.outcome = *refused;
    return r;
  }
  switch (cmd.command) {
    case CommandCode::kArm:
      r.action = Admission::kArmRequest;
      return r;
    case CommandCode::kArmConfirm:
      challenge_open_ = false;  // single use, whatever the outcome
      // Expired, or issued "after" now: a time line that ran backwards is not the challenge's.
      if (now_ns > expires_ns_ || now_ns < issued_ns_) {
        r.outcome = CommandOutcome::kExpired;
        return r;
      }
      if (!cfg_.authenticated && (cmd.auth & proto::auth::kNonceMask) != nonce_) {
        r.outcome = CommandOutcome::kWrongNonce;
        return r;
      }
      r.action = Admission::kApply;
      return r;
    case CommandCode::kDisarm:
      challenge_open_ = false;
      r.action = Admission::kApply;
      return r;
    case CommandCode::kSelectController:
    case CommandCode::kStartTrajectory:
    case CommandCode::kHold:
      r.action = Admission::kApply;
      return r;
  }
  r.outcome = CommandOutcome::kBadArgument;
  return r;
}

std::uint32_t CommandAuthority::open_challenge(TimeNs now_ns) {
  if (challenge_open_) {
    ++counters_.challenges_superseded;
  }
  challenge_open_ = true;
  nonce_ = rng_.next_nonce();
  issued_ns_ = now_ns;
  expires_ns_ = now_ns + validity_ns_;
  ++counters_.challenges_issued;
  return nonce_;
}

void CommandAuthority::cancel_challenge() {
  if (challenge_open_) {
    challenge_open_ = false;
    ++counters_.challenges_cancelled;
  }
}

void CommandAuthority::record(proto::CommandOutcome outcome) {
  const auto i = static_cast<std::size_t>(outcome);
  if (i < counters_.outcomes.size()) {
    ++counters_.outcomes[i];
  }
}

bool CommandAuthority::reply_allowed(TimeNs now_ns) {
  if (now_ns != reply_step_ns_) {
    reply_step_ns_ = now_ns;
    replies_this_step_ = 0;
  }
  if (replies_this_step_ >= kMaxRepliesPerStep) {
    ++counters_.replies_suppressed;
    return false;
  }
  ++replies_this_step_;
  return true;
}

void CommandAuthority::hold_sync(const proto::Sync& sync) {
  if (pending_count_ == pending_syncs_.size()) {
    ++counters_.sync_unauthenticated;  // the oldest candidate never got its SyncAuth
    std::move(pending_syncs_.begin() + 1, pending_syncs_.end(), pending_syncs_.begin());
    --pending_count_;
  }
  pending_syncs_[pending_count_++] = sync;
}

bool CommandAuthority::release_sync(const proto::SyncAuth& sa, proto::Sync& out) {
  if (pending_count_ == 0) {
    ++counters_.sync_unauthenticated;
    return false;
  }
  const std::uint16_t data_id = proto::data_id(*proto::find_spec(proto::MessageKind::kSync, 0));
  // Newest first: the genuine Sync is normally the last one before its SyncAuth.
  for (std::size_t k = pending_count_; k-- > 0;) {
    const proto::Sync& c = pending_syncs_[k];
    if (sa.sim_time_low_ms != (c.sim_time_ms & 0xFFFFU) ||
        proto::auth::sync_mac(cfg_.key, data_id, c.step_index, c.sim_time_ms) !=
            (sa.mac & proto::auth::kMacMask)) {
      continue;
    }
    const proto::Sync verified = c;
    // Every other candidate is dropped unverified: older ones belong to no later SyncAuth.
    counters_.sync_unauthenticated += pending_count_ - 1U;
    pending_count_ = 0;
    if (sync_seen_ && verified.sim_time_ms <= last_sync_ms_) {
      ++counters_.sync_stale;
      return false;
    }
    sync_seen_ = true;
    last_sync_ms_ = verified.sim_time_ms;
    ++counters_.sync_authenticated;
    out = verified;
    return true;
  }
  ++counters_.sync_bad_mac;  // the candidates keep waiting for their own SyncAuth
  return false;
}

}  // namespace auv::firmware
