#include "auv/hal/random.hpp"

#include <sys/random.h>

#include <cerrno>
#include <cstddef>

namespace auv::hal {

std::optional<std::uint64_t> random_u64() {
  std::uint64_t v = 0;
  auto* p = reinterpret_cast<std::uint8_t*>(&v);
  std::size_t got = 0;
  while (got < sizeof(v)) {
    const ssize_t r = getrandom(p + got, sizeof(v) - got, 0);
    if (r < 0) {
      if (errno == EINTR) {
        continue;
      }
      return std::nullopt;
    }
    got += static_cast<std::size_t>(r);
  }
  return v;
}

}  // namespace auv::hal
