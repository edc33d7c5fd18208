// LogThread: the one non-real-time thread that empties the loop's hand-over rings (the frame
// log, FrameLog in candump_log.hpp, and the loop's event log, firmware/loop_events.hpp) to files,
// so that the loop itself never formats, writes or blocks.
//
// Contract:
//   - start-up: register every drain with add_drain() (e.g. [&] { frame_log.drain(); }), then
//     start(). add_drain() after start() is refused (returns false): the list is fixed while the
//     thread runs, so it is read without a lock.
//   - running: every period (10 ms by default; 10-20 ms keeps a 4096-record ring far from full
//     at auv-fw's ~1000 frames/s) the thread calls each drain once, in registration order. A
//     drain must empty what is waiting and return; it runs on the log thread only (it is the
//     consumer of its ring).
//   - stop(): call it after the producers stopped pushing (the loop returned). It wakes the
//     thread, which runs one last pass over every drain (so everything pushed before stop() is
//     written) and exits; stop() joins it. Idempotent; the destructor calls it.
//   - the thread runs SCHED_OTHER (it lowers itself if it inherited SCHED_FIFO from its creator)
//     on a 256 KiB stack (with mlockall(MCL_FUTURE) a default 8 MiB stack would be locked and
//     resident). Start it before the loop's real-time set-up so that it does not inherit the
//     loop's CPU affinity either.
// The loop thread never touches the LogThread: its only contact is the rings' try_push().
#pragma once

#include <pthread.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

namespace auv::hal {

class LogThread {
 public:
  using Drain = std::function<void()>;
  static constexpr std::int64_t kDefaultPeriodNs = 10'000'000;
  static constexpr std::size_t kStackBytes = std::size_t{256} * 1024U;

  explicit LogThread(std::int64_t period_ns = kDefaultPeriodNs);
  ~LogThread();
  LogThread(const LogThread&) = delete;
  LogThread& operator=(const LogThread&) = delete;

  /// Start-up only: adds a drain called every period and once at stop(). False once started.
  bool add_drain(Drain drain);
  /// Starts the thread. False with the reason in `error` (already started, pthread failure).
  bool start(std::string& error);
  /// Final pass over every drain, then joins the thread. No-op when not running.
  void stop();

  bool running() const { return running_; }
  /// Completed passes over the drain list (the final one included).
  std::uint64_t passes() const { return passes_.load(std::memory_order_relaxed); }
  std::int64_t period_ns() const { return period_ns_; }

 private:
  static void* entry(void* self);
  void run();
  void pass();

  std::int64_t period_ns_;
  std::vector<Drain> drains_;
  pthread_t thread_{};
  bool running_ = false;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_requested_ = false;  ///< guarded by mutex_
  std::atomic<std::uint64_t> passes_{0};
};

}  // namespace auv::hal
