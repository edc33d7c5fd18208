#include "auv/hal/log_thread.hpp"

#include <sched.h>

#include <chrono>
#include <cstring>
#include <utility>

namespace auv::hal {

LogThread::LogThread(std::int64_t period_ns)
    : period_ns_(period_ns > 0 ? period_ns : kDefaultPeriodNs) {}

LogThread::~LogThread() {
  stop();
}

bool LogThread::add_drain(Drain drain) {
  if (running_ || !drain) {
    return false;
  }
  drains_.push_back(std::move(drain));
  return true;
}

bool LogThread::start(std::string& error) {
  if (running_) {
    error = "log thread already running";
    return false;
  }
  stop_requested_ = false;
  pthread_attr_t attr;
  int rc = pthread_attr_init(&attr);
  if (rc == 0) {
    rc = pthread_attr_setstacksize(&attr, kStackBytes);
    // Never inherit the creator's SCHED_FIFO: the logger must not compete with the loop.
    if (rc == 0) {
      rc = pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
    }
    if (rc == 0) {
      rc = pthread_attr_setschedpolicy(&attr, SCHED_OTHER);
    }
    if (rc == 0) {
      sched_param p{};
      p.sched_priority = 0;
      rc = pthread_attr_setschedparam(&attr, &p);
    }
    if (rc == 0) {
      rc = pthread_create(&thread_, &attr, &LogThread::entry, this);
    }
    pthread_attr_destroy(&attr);
  }
  if (rc != 0) {
    error = std::string("log thread: ") + std::strerror(rc);
    return false;
  }
  running_ = true;
  return true;
}

void LogThread::stop() {
  if (!running_) {
    return;
  }
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    stop_requested_ = true;
  }
  wake_.notify_one();
  (void)pthread_join(thread_, nullptr);
  running_ = false;
}

void* LogThread::entry(void* self) {
  static_cast<LogThread*>(self)->run();
  return nullptr;
}

void LogThread::pass() {
  for (const Drain& d : drains_) {
    d();
  }
  passes_.fetch_add(1, std::memory_order_relaxed);
}

void LogThread::run() {
  const auto period = std::chrono::nanoseconds(period_ns_);
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_requested_) {
    lock.unlock();
    pass();
    lock.lock();
    (void)wake_.wait_for(lock, period, [this] { return stop_requested_; });
  }
  lock.unlock();
  pass();  // everything pushed before stop() was requested
}

}  // namespace auv::hal
