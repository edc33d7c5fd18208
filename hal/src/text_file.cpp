#include "auv/hal/text_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>

namespace auv::hal {

namespace {

/// What a lead byte `c` starts: the sequence's length (1 for ASCII; 0 for a byte that starts
/// none: a continuation byte, C0/C1 (overlong) or F5..FF) and the allowed range of its second
/// byte, which excludes overlong forms, the surrogates and code points above U+10FFFF.
struct Lead {
  std::size_t len = 0;
  unsigned lo = 0x80U;
  unsigned hi = 0xBFU;
};

Lead lead_byte(unsigned c) {
  if (c < 0x80U) {
    return {1, 0x80U, 0xBFU};
  }
  if (c >= 0xC2U && c <= 0xDFU) {
    return {2, 0x80U, 0xBFU};
  }
  if (c >= 0xE0U && c <= 0xEFU) {
    return {3, c == 0xE0U ? 0xA0U : 0x80U, c == 0xEDU ? 0x9FU : 0xBFU};
  }
  if (c >= 0xF0U && c <= 0xF4U) {
    return {4, c == 0xF0U ? 0x90U : 0x80U, c == 0xF4U ? 0x8FU : 0xBFU};
  }
  return {};
}

/// Length of the well-formed UTF-8 sequence that starts `rest` (non-empty), or 0 when its
/// first byte starts none, the sequence is truncated or a following byte is out of range.
std::size_t sequence_length(std::string_view rest) {
  const auto* s = reinterpret_cast<const unsigned char*>(rest.data());
  const Lead lead = lead_byte(s[0]);
  if (lead.len == 1) {
    return 1;
  }
  if (lead.len == 0 || rest.size() < lead.len) {
    return 0;
  }
  if (s[1] < lead.lo || s[1] > lead.hi) {
    return 0;
  }
  for (std::size_t k = 2; k < lead.len; ++k) {
    if (s[k] < 0x80U || s[k] > 0xBFU) {
      return 0;
    }
  }
  return lead.len;
}

}  // namespace

std::size_t first_invalid_utf8(std::string_view text) {
  std::size_t i = 0;
  while (i < text.size()) {
    const std::size_t len = sequence_length(text.substr(i));
    if (len == 0) {
      return i;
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
