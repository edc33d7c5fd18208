// Whole-file text input for the project's TOML readers (auv-fw config, scenario files, the
// simulator node config): one place that reads a file with clear errors and checks that the
// text is UTF-8 before any parser sees it. toml++ 3.3.0 (Debian 12) reaches
// __builtin_unreachable on some invalid UTF-8 (upstream tomlplusplus#295, fixed by PR #305), so
// every reader calls first_invalid_utf8() on its text, from a file or not.
// Start-up and tool code only: allocates, blocks on read(2).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace auv::hal {

/// Largest file read_text_file() reads by default: far above any config or scenario file.
inline constexpr std::size_t kMaxTextFileBytes = 1U << 20U;

/// Byte offset of the first byte that does not start a well-formed UTF-8 sequence (RFC 3629:
/// no overlong forms, no surrogates U+D800..DFFF, nothing above U+10FFFF, no truncated
/// sequence), or std::string_view::npos when all of `text` is valid UTF-8.
std::size_t first_invalid_utf8(std::string_view text);

/// "invalid UTF-8 at byte offset N" for `text`, or an empty string when it is valid.
std::string utf8_error(std::string_view text);

/// Reads all of `path` into `out`. false with `error` set to one line naming the path when the
/// file is missing, is a directory, cannot be opened or read (the errno text), is larger than
/// `max_bytes`, or is not valid UTF-8 (with the byte offset). Regular files, pipes and character
/// devices are read to their end.
bool read_text_file(const std::string& path, std::string& out, std::string& error,
                    std::size_t max_bytes = kMaxTextFileBytes);

}  // namespace auv::hal
