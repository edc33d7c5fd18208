// SpscRing: a fixed-capacity, lock-free, single-producer single-consumer queue of trivially
// copyable items, for handing data from the control loop to a non-real-time thread (frame log,
// event log) without allocating, locking or blocking in the loop.
//
// Contract:
//   - exactly one thread calls try_push() and exactly one (possibly other) thread calls
//     try_pop(); size() and dropped() may be read from either;
//   - try_push() and try_pop() are wait-free, never allocate and never throw;
//   - a push into a full ring is refused and counted in dropped(), so the producer never waits
//     for the consumer (the loop's period always wins over the log).
// Capacity is a power of two; one slot is never left unused (indices run freely and wrap).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace auv::hal {

template <typename T, std::size_t Capacity>
class SpscRing {
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0,
                "SpscRing capacity must be a power of two");
  static_assert(std::is_trivially_copyable_v<T>, "SpscRing items are copied without locks");

 public:
  static constexpr std::size_t kCapacity = Capacity;

  /// Producer side. False (and counted) when the ring is full.
  bool try_push(const T& item) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    const std::size_t tail = tail_.load(std::memory_order_acquire);
    if (head - tail >= Capacity) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    slots_[head & (Capacity - 1)] = item;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Consumer side. False when the ring is empty.
  bool try_pop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    const std::size_t head = head_.load(std::memory_order_acquire);
    if (tail == head)
      return false;
    out = slots_[tail & (Capacity - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  /// Items waiting (a snapshot; exact only when called by the producer or the consumer alone).
  std::size_t size() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }
  /// Pushes refused because the ring was full, since construction.
  std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  std::array<T, Capacity> slots_{};
  alignas(64) std::atomic<std::size_t> head_{0};  ///< next slot to write (producer)
  alignas(64) std::atomic<std::size_t> tail_{0};  ///< next slot to read (consumer)
  alignas(64) std::atomic<std::uint64_t> dropped_{0};
};

}  // namespace auv::hal
