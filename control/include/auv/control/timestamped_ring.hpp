// One fixed-capacity ring of timestamped samples for every history the vehicle and the plant keep
// (the simulator's DVL ping window, the time-delay estimator's periods). Header-only, no
// allocation, no exceptions: a ring is a std::array of N entries and three integers.
//
// A push into a full ring overwrites the oldest entry and counts it (overwrites(), saturating
// 64-bit), so a caller that must not lose samples can check full() first and a caller that keeps
// a window (the latest N) reads how much history has rolled out. Entries are read by age
// (from_newest(0) is the newest), by position (from_oldest(0) is the oldest), by time
// (newest_at_or_before(t_ns), first_after(t_ns)) or iterated oldest -> newest, and consumed from
// the oldest end (pop_oldest(), drop_before(t_ns), keep_from(t_ns)), as a queue of samples
// waiting for their time is.
#pragma once

#include <array>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <limits>

namespace auv::control {

template <typename T, std::size_t N>
class TimestampedRing {
  static_assert(N >= 1, "a ring holds at least one entry");

 public:
  /// One sample: its time (the caller's clock, ns) and its value.
  struct Entry {
    std::int64_t t_ns = 0;
    T value{};
  };

  /// Iterates the stored entries oldest -> newest. Invalidated by push() and clear().
  class ConstIterator {
   public:
    using iterator_category = std::forward_iterator_tag;
    using value_type = Entry;
    using difference_type = std::ptrdiff_t;
    using pointer = const Entry*;
    using reference = const Entry&;

    ConstIterator() = default;
    ConstIterator(const TimestampedRing* ring, std::size_t pos) : ring_(ring), pos_(pos) {}
    reference operator*() const { return ring_->from_oldest(pos_); }
    pointer operator->() const { return &ring_->from_oldest(pos_); }
    ConstIterator& operator++() {
      ++pos_;
      return *this;
    }
    ConstIterator operator++(int) {
      ConstIterator before = *this;
      ++pos_;
      return before;
    }
    bool operator==(const ConstIterator& other) const {
      return ring_ == other.ring_ && pos_ == other.pos_;
    }

   private:
    const TimestampedRing* ring_ = nullptr;
    std::size_t pos_ = 0;
  };

  static constexpr std::size_t capacity() { return N; }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  bool full() const { return size_ == N; }
  /// Entries overwritten by a push into a full ring since construction (clear() keeps it).
  std::uint64_t overwrites() const { return overwrites_; }

  /// Appends a sample as the newest; when full, it replaces the oldest (counted in overwrites()).
  void push(std::int64_t t_ns, const T& value) {
    if (size_ < N) {
      slots_[index(size_)] = Entry{t_ns, value};
      ++size_;
      return;
    }
    slots_[oldest_] = Entry{t_ns, value};
    oldest_ = (oldest_ + 1) % N;
    if (overwrites_ < std::numeric_limits<std::uint64_t>::max()) {
      ++overwrites_;
    }
  }

  /// Empties the ring (the overwrite count is kept: it counts over the ring's life).
  void clear() {
    oldest_ = 0;
    size_ = 0;
  }

  /// The entry i places after the oldest (0 = oldest). Precondition: i < size().
  const Entry& from_oldest(std::size_t i) const {
    assert(i < size_);
    return slots_[index(i)];
  }
  Entry& from_oldest(std::size_t i) {
    assert(i < size_);
    return slots_[index(i)];
  }
  /// The entry k places before the newest (0 = newest). Precondition: k < size().
  const Entry& from_newest(std::size_t k) const { return from_oldest(size_ - 1 - k); }
  Entry& from_newest(std::size_t k) { return from_oldest(size_ - 1 - k); }
  /// Precondition for both: !empty().
  const Entry& newest() const { return from_newest(0); }
  Entry& newest() { return from_newest(0); }
  const Entry& oldest() const { return from_oldest(0); }
  Entry& oldest() { return from_oldest(0); }

  /// The most recently pushed entry whose time is at or before t_ns, or nullptr when every
  /// stored entry is later (or the ring is empty). With times pushed in non-decreasing order
  /// (every user's case) this is the newest sample at or before t_ns.
  const Entry* newest_at_or_before(std::int64_t t_ns) const {
    for (std::size_t k = 0; k < size_; ++k) {
      const Entry& e = from_newest(k);
      if (e.t_ns <= t_ns) {
        return &e;
      }
    }
    return nullptr;
  }

  /// Position (from_oldest) of the oldest entry later than t_ns, or size() when none is. With
  /// non-decreasing times every entry before it is at or before t_ns.
  std::size_t first_after(std::int64_t t_ns) const {
    std::size_t i = 0;
    while (i < size_ && from_oldest(i).t_ns <= t_ns) {
      ++i;
    }
    return i;
  }

  /// Removes the oldest entry (not an overwrite). Precondition: !empty().
  void pop_oldest() {
    assert(size_ > 0);
    oldest_ = (oldest_ + 1) % N;
    --size_;
  }

  /// Removes the newest entry (taking back the last push). Precondition: !empty().
  void pop_newest() {
    assert(size_ > 0);
    --size_;
  }

  /// Removes entries from the oldest end while they are earlier than t_ns; returns how many.
  std::size_t drop_before(std::int64_t t_ns) {
    std::size_t dropped = 0;
    while (size_ > 0 && oldest().t_ns < t_ns) {
      pop_oldest();
      ++dropped;
    }
    return dropped;
  }

  /// Removes entries from the oldest end while the one after them is at or before t_ns, so the
  /// oldest kept is the newest at or before t_ns when there is one (the left end an
  /// interpolation at t_ns needs); never empties the ring. Returns how many it removed.
  std::size_t keep_from(std::int64_t t_ns) {
    std::size_t dropped = 0;
    while (size_ >= 2 && from_oldest(1).t_ns <= t_ns) {
      pop_oldest();
      ++dropped;
    }
    return dropped;
  }

  ConstIterator begin() const { return ConstIterator(this, 0); }
  ConstIterator end() const { return ConstIterator(this, size_); }

 private:
  /// Slot of the entry i places after the oldest.
  std::size_t index(std::size_t i) const { return (oldest_ + i) % N; }

  std::array<Entry, N> slots_{};
  std::size_t oldest_ = 0;  ///< slot of the oldest entry
  std::size_t size_ = 0;
  std::uint64_t overwrites_ = 0;
};

}  // namespace auv::control
