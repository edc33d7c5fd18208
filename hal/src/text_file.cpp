#include "auv/hal/text_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>

namespace auv::hal {

std::size_t first_invalid_utf8(std::string_view text) {
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  std::size_t i = 0;
  while (i < n) {
    const unsigned c = s[i];
    if (c < 0x80U) {
      ++i;
      continue;
    }
    std::size_t len = 0;
    unsigned lo = 0x80U;  // allowed range of the second byte (excludes overlongs, surrogates)
    unsigned hi = 0xBFU;
    if (c >= 0xC2U && c <= 0xDFU) {
      len = 2;
    } else if (c >= 0xE0U && c <= 0xEFU) {
      len = 3;
      lo = c == 0xE0U ? 0xA0U : 0x80U;
      hi = c == 0xEDU ? 0x9FU : 0xBFU;
    } else if (c >= 0xF0U && c <= 0xF4U) {
      len = 4;
      lo = c == 0xF0U ? 0x90U : 0x80U;
      hi = c == 0xF4U ? 0x8FU : 0xBFU;
    } else {
      return i;  // a continuation byte, C0/C1 (overlong) or F5..FF
    }
    if (n - i < len) {
      return i;
    }
    if (s[i + 1] < lo || s[i + 1] > hi) {
      return i;
    }
    for (std::size_t k = 2; k < len; ++k) {
      if (s[i + k] < 0x80U || s[i + k] > 0xBFU) {
        return i;
      }
    }
    i += len;
  }
  return std::string_view::npos;
}

std::string utf8_error(std::string_view text) {
  const std::size_t at = first_invalid_utf8(text);
  if (at == std::string_view::npos) {
    return {};
  }
  return "invalid UTF-8 at byte offset " + std::to_string(at);
}

bool read_text_file(const std::string& path, std::string& out, std::string& error,
                    std::size_t max_bytes) {
  out.clear();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    error = path + ": " +
            (e == ENOENT ? std::string("no such file")
                         : "cannot open: " + std::string(std::strerror(e)));
    return false;
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    error = path + ": cannot stat: " + std::strerror(errno);
    ::close(fd);
    return false;
  }
  if (S_ISDIR(st.st_mode)) {
    error = path + ": is a directory, not a file";
    ::close(fd);
    return false;
  }
  char buf[8192];
  for (;;) {
    const ssize_t got = ::read(fd, buf, sizeof buf);
    if (got < 0) {
      if (errno == EINTR) {
        continue;
      }
      error = path + ": cannot read: " + std::strerror(errno);
      ::close(fd);
      return false;
    }
    if (got == 0) {
      break;
    }
    if (out.size() + static_cast<std::size_t>(got) > max_bytes) {
      error = path + ": larger than " + std::to_string(max_bytes) + " bytes";
      ::close(fd);
      return false;
    }
    out.append(buf, static_cast<std::size_t>(got));
  }
  ::close(fd);
  if (const std::string bad = utf8_error(out); !bad.empty()) {
    error = path + ": " + bad;
    return false;
  }
  return true;
}

}  // namespace auv::hal
