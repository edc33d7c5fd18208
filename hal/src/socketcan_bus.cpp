#include "auv/hal/socketcan_bus.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

#include "auv/hal/clock.hpp"
#include "auv/hal/time.hpp"

namespace auv::hal {

namespace {
// Bounded work per receive() call: error frames are consumed in the loop, never unboundedly.
constexpr int kMaxFramesPerReceive = 32;

std::string errno_text(const char* step, int err) {
  std::string s(step);
  s += ": ";
  s += std::strerror(err);
  return s;
}

/// What a received frame's control messages carried: the kernel's receive stamp
/// (SO_TIMESTAMPNS, CLOCK_REALTIME) and its cumulative drop counter (SO_RXQ_OVFL), each if sent.
struct ControlData {
  bool have_ts = false;
  timespec ts{};
  bool have_drops = false;
  std::uint32_t drops = 0;
};

ControlData read_control(msghdr& msg) {
  ControlData out;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET) {
      continue;
    }
    if (c->cmsg_type == SO_TIMESTAMPNS) {
      std::memcpy(&out.ts, CMSG_DATA(c), sizeof(out.ts));
      out.have_ts = true;
    } else if (c->cmsg_type == SO_RXQ_OVFL) {
      std::memcpy(&out.drops, CMSG_DATA(c), sizeof(out.drops));
      out.have_drops = true;
    }
  }
  return out;
}

/// The frame of a data or remote can_frame (dlc checked by the caller), stamped in
/// CLOCK_MONOTONIC: the kernel's stamp mapped through the current realtime offset when there
/// is one, else the time of reading.
void unpack_frame(const can_frame& cf, const ControlData& ctl, RxFrame& out) {
  out.frame = CanFrame{};
  out.frame.extended = (cf.can_id & CAN_EFF_FLAG) != 0;
  out.frame.rtr = (cf.can_id & CAN_RTR_FLAG) != 0;
  out.frame.id = cf.can_id & (out.frame.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
  out.frame.len = cf.can_dlc;
  std::memcpy(out.frame.data.data(), cf.data, cf.can_dlc);
  const std::int64_t mono_now = monotonic_ns();
  if (ctl.have_ts) {
    const std::int64_t wall = static_cast<std::int64_t>(ctl.ts.tv_sec) * kNsPerS + ctl.ts.tv_nsec;
    // Kernel stamps are CLOCK_REALTIME; map to CLOCK_MONOTONIC through the current offset.
    out.wall_time_ns = wall;
    out.timestamp_ns = wall - (realtime_ns() - mono_now);
  } else {
    out.wall_time_ns = realtime_ns();
    out.timestamp_ns = mono_now;
  }
}
}  // namespace

SocketCanBus::~SocketCanBus() {
  close();
}

void SocketCanBus::close() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

bool SocketCanBus::open(const SocketCanConfig& config, std::string& error) {
  close();
  config_ = config;
  stats_ = BusStats{};
  have_kernel_drops_ = false;
  kernel_drops_ = 0;
  need_reopen_ = false;
  for (const std::uint32_t id : config_.accept_ids) {
    if (id > kMaxStandardId) {
      error = "filter id 0x" + std::to_string(id) + " is not an 11-bit identifier";
      return false;
    }
  }
  if (config_.interface.empty() || config_.interface.size() >= IFNAMSIZ) {
    error = "interface name must be 1.." + std::to_string(IFNAMSIZ - 1) + " characters";
    return false;
  }
  return open_socket(error);
}

bool SocketCanBus::open_socket(std::string& error) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    error = errno_text("socket(PF_CAN, SOCK_RAW, CAN_RAW)", errno);
    return false;
  }
  const unsigned ifindex = if_nametoindex(config_.interface.c_str());
  if (ifindex == 0) {
    error = errno_text(("if_nametoindex(" + config_.interface + ")").c_str(), errno);
    ::close(fd);
    return false;
  }
  // Exact-ID filters, candump style: matching on EFF and RTR flags too, so only standard data
  // frames with these IDs pass.
  if (!config_.accept_ids.empty()) {
    std::vector<can_filter> filters;
    filters.reserve(config_.accept_ids.size());
    for (const std::uint32_t id : config_.accept_ids) {
      filters.push_back(can_filter{id, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG});
    }
    if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                   static_cast<socklen_t>(filters.size() * sizeof(can_filter))) != 0) {
      error = errno_text("setsockopt(CAN_RAW_FILTER)", errno);
      ::close(fd);
      return false;
    }
  }
  const can_err_mask_t err_mask = CAN_ERR_MASK;
  if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask)) != 0) {
    error = errno_text("setsockopt(CAN_RAW_ERR_FILTER)", errno);
    ::close(fd);
    return false;
  }
  const int own = config_.receive_own ? 1 : 0;
  if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof(own)) != 0) {
    error = errno_text("setsockopt(CAN_RAW_RECV_OWN_MSGS)", errno);
    ::close(fd);
    return false;
  }
  const int one = 1;
  if (setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof(one)) != 0) {
    error = errno_text("setsockopt(SO_TIMESTAMPNS)", errno);
    ::close(fd);
    return false;
  }
  if (setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof(one)) != 0) {
    error = errno_text("setsockopt(SO_RXQ_OVFL)", errno);
    ::close(fd);
    return false;
  }
  if (config_.rcvbuf_bytes > 0) {
    // As candump -r: try the privileged variant first, which may exceed rmem_max.
    const int size = config_.rcvbuf_bytes;
    if (setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &size, sizeof(size)) != 0 &&
        setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &size, sizeof(size)) != 0) {
      error = errno_text("setsockopt(SO_RCVBUF)", errno);
      ::close(fd);
      return false;
    }
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(ifindex);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    error = errno_text(("bind(" + config_.interface + ")").c_str(), errno);
    ::close(fd);
    return false;
  }
  fd_ = fd;
  return true;
}

void SocketCanBus::maybe_reopen() {
  const std::int64_t now = monotonic_ns();
  if (now - last_reopen_attempt_ns_ < config_.reopen_interval_ms * kNsPerMs) {
    return;
  }
  last_reopen_attempt_ns_ = now;
  const int old_fd = fd_;
  fd_ = -1;
  std::string error;
  if (open_socket(error)) {
    if (old_fd >= 0) {
      ::close(old_fd);
    }
    need_reopen_ = false;
    have_kernel_drops_ = false;
    ++stats_.reopens;
  } else {
    fd_ = old_fd;
  }
}

SendResult SocketCanBus::send(const CanFrame& frame) {
  if (need_reopen_) {
    maybe_reopen();
  }
  if (fd_ < 0 || frame.len > CAN_MAX_DLEN || frame.error ||
      frame.id > (frame.extended ? kMaxExtendedId : kMaxStandardId)) {
    ++stats_.tx_errors;
    return SendResult::kError;
  }
  can_frame cf{};
  cf.can_id = frame.id | (frame.extended ? CAN_EFF_FLAG : 0U) | (frame.rtr ? CAN_RTR_FLAG : 0U);
  cf.can_dlc = frame.len;
  std::memcpy(cf.data, frame.data.data(), frame.len);
  const ssize_t n = ::send(fd_, &cf, CAN_MTU, MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(CAN_MTU)) {
    ++stats_.tx_frames;
    return SendResult::kSent;
  }
  const int err = n < 0 ? errno : EIO;
  stats_.last_errno = err;
  if (err == ENOBUFS || err == EAGAIN) {
    ++stats_.tx_no_space;
    return SendResult::kNoSpace;
  }
  if (err == ENODEV || err == ENXIO) {
    need_reopen_ = true;
  }
  ++stats_.tx_errors;
  return SendResult::kError;
}

void SocketCanBus::handle_error_frame(std::uint32_t can_id, std::span<const std::uint8_t> data) {
  ++stats_.error_frames;
  const std::uint32_t err_class = can_id & CAN_ERR_MASK;
  if ((err_class & CAN_ERR_BUSOFF) != 0) {
    if (!stats_.bus_off) {
      ++stats_.bus_off_events;
    }
    stats_.bus_off = true;
  }
  if ((err_class & CAN_ERR_RESTARTED) != 0) {
    stats_.bus_off = false;
  }
  // Controller problems that mean "error active again" also end a bus-off episode.
  if ((err_class & CAN_ERR_CRTL) != 0 && data.size() > 1 && data[1] == 0x40 /*ACTIVE*/) {
    stats_.bus_off = false;
  }
}

bool SocketCanBus::receive(RxFrame& out) {
  if (need_reopen_) {
    maybe_reopen();
  }
  if (fd_ < 0) {
    return false;
  }
  can_frame cf{};
  iovec iov{&cf, sizeof(cf)};
  // Control buffer for one timespec (SO_TIMESTAMPNS) and one uint32 (SO_RXQ_OVFL).
  alignas(cmsghdr)
      std::array<char, CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))>
          control{};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  for (int i = 0; i < kMaxFramesPerReceive; ++i) {
    msg.msg_control = control.data();
    msg.msg_controllen = control.size();
    msg.msg_flags = 0;
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      if (retry_after_receive_error(errno)) {
        continue;
      }
      return false;
    }
    if (n != static_cast<ssize_t>(CAN_MTU) || (msg.msg_flags & MSG_TRUNC) != 0) {
      ++stats_.rx_errors;
      continue;
    }
    const ControlData ctl = read_control(msg);
    if (ctl.have_drops) {
      count_kernel_drops(ctl.drops);
    }
    if ((cf.can_id & CAN_ERR_FLAG) != 0) {
      handle_error_frame(cf.can_id, std::span<const std::uint8_t>(cf.data, CAN_MAX_DLEN));
      continue;
    }
    if (cf.can_dlc > CAN_MAX_DLEN) {
      ++stats_.rx_errors;
      continue;
    }
    unpack_frame(cf, ctl, out);
    stats_.bus_off = false;
    ++stats_.rx_frames;
    return true;
  }
  return false;
}

bool SocketCanBus::retry_after_receive_error(int err) {
  if (err == EAGAIN || err == EWOULDBLOCK) {
    return false;
  }
  if (err == EINTR) {
    return true;
  }
  // ENETDOWN (interface down) is reported once per event; the socket stays usable.
  stats_.last_errno = err;
  ++stats_.rx_errors;
  if (err == ENODEV || err == ENXIO) {
    need_reopen_ = true;
  }
  return false;
}

void SocketCanBus::count_kernel_drops(std::uint32_t drops) {
  // The kernel counter is per socket and cumulative; take the difference (it wraps).
  if (have_kernel_drops_) {
    stats_.rx_drops += static_cast<std::uint32_t>(drops - kernel_drops_);
  } else {
    stats_.rx_drops += drops;
  }
  kernel_drops_ = drops;
  have_kernel_drops_ = true;
}

bool SocketCanBus::wait_readable(int timeout_ms) const {
  if (fd_ < 0) {
    return false;
  }
  pollfd p{fd_, POLLIN, 0};
  return ::poll(&p, 1, timeout_ms) > 0 && (p.revents & POLLIN) != 0;
}

}  // namespace auv::hal
