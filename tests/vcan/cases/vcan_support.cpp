#include "vcan_support.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include "auv/hal/clock.hpp"

namespace auv::vcan_test {

int sh(const std::string& command) {
  // NOLINTNEXTLINE(bugprone-command-processor): the test drives the guest's tools through sh
  const int rc = std::system(command.c_str());
  if (rc == -1 || !WIFEXITED(rc)) {
    return -1;
  }
  return WEXITSTATUS(rc);
}

void sleep_ms(int ms) {
  std::this_thread::sleep_for(std::chrono::milliseconds(ms));
}

bool receive_within(hal::SocketCanBus& bus, hal::RxFrame& out, int timeout_ms) {
  const std::int64_t end = hal::monotonic_ns() + std::int64_t{timeout_ms} * 1'000'000;
  while (hal::monotonic_ns() < end) {
    if (bus.receive(out)) {
      return true;
    }
    bus.wait_readable(20);
  }
  return bus.receive(out);
}

std::vector<hal::RxFrame> drain(hal::SocketCanBus& bus, int quiet_ms, int max_ms) {
  std::vector<hal::RxFrame> frames;
  const std::int64_t end = hal::monotonic_ns() + std::int64_t{max_ms} * 1'000'000;
  hal::RxFrame rx;
  while (hal::monotonic_ns() < end && receive_within(bus, rx, quiet_ms)) {
    frames.push_back(rx);
  }
  return frames;
}

bool open_bus(hal::SocketCanBus& bus, const hal::SocketCanConfig& cfg, std::string& error) {
  return bus.open(cfg, error);
}

std::vector<hal::CandumpRecord> read_log(const std::string& path) {
  std::vector<hal::CandumpRecord> out;
  hal::CandumpReader reader;
  std::string error;
  if (!reader.open(path, error)) {
    return out;
  }
  hal::CandumpRecord rec;
  while (reader.next(rec)) {
    out.push_back(rec);
  }
  return out;
}

Candump::Candump(const std::string& interface, const std::string& path)
    : interface_(interface), path_(path), pid_(fork()) {
  if (pid_ == 0) {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) {
      _exit(126);
    }
    dup2(fd, STDOUT_FILENO);
    execlp("candump", "candump", "-L", interface.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
}

Candump::~Candump() {
  stop();
}

bool Candump::wait_ready() {
  for (int i = 0; i < 40; ++i) {
    sh("cansend " + interface_ + " 7F0#00");
    sleep_ms(250);
    std::ifstream in(path_);
    std::stringstream ss;
    ss << in.rdbuf();
    if (ss.str().find(" 7F0#00") != std::string::npos) {
      return true;
    }
  }
  return false;
}

void Candump::stop() {
  if (pid_ > 0) {
    kill(pid_, SIGINT);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }
}

}  // namespace auv::vcan_test
