// The OS entropy source: the seed of the arm challenge's nonce generator
// (proto::auth::NonceGenerator) when the config gives none.
#pragma once

#include <cstdint>
#include <optional>

namespace auv::hal {

/// 64 bits from the OS (getrandom(2), blocking until the kernel's pool is initialised). Start-up
/// only: a system call. nullopt when the call fails (the caller refuses to start rather than use a
/// weak seed).
std::optional<std::uint64_t> random_u64();

}  // namespace auv::hal
