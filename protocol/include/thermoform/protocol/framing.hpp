#pragma once
// Newline-delimited framing: one JSON-RPC message per line.

#include <cstddef>
#include <functional>
#include <string>
#include <string_view>

namespace thermoform::protocol {

/// Largest accepted line in bytes, newline excluded (1 MiB).
inline constexpr std::size_t max_line_bytes = std::size_t{1} << 20;

/// Splits a byte stream into lines incrementally. Bytes can arrive in any chunking; a
/// line longer than the cap is discarded up to its newline and reported once, so one
/// oversized message costs the client an error but not the connection.
class LineSplitter {
 public:
  /// on_line gets each complete line (without "\n" and a trailing "\r");
  /// on_oversized is called once per discarded line, when its size first exceeds the cap.
  LineSplitter(std::function<void(std::string_view)> on_line, std::function<void()> on_oversized,
               std::size_t cap_bytes = max_line_bytes);

  /// Feeds the next chunk of bytes. Throws nothing itself; exceptions from the callbacks propagate.
  void feed(std::string_view bytes);

  /// Bytes buffered of the current, unfinished line.
  [[nodiscard]] std::size_t pending_bytes() const noexcept { return buffer_.size(); }

 private:
  std::function<void(std::string_view)> on_line_;
  std::function<void()> on_oversized_;
  std::size_t cap_bytes_;
  std::string buffer_;
  bool discarding_ = false;
};

/// True when bytes are well-formed UTF-8 (no overlongs, no surrogates, nothing above U+10FFFF).
[[nodiscard]] bool is_valid_utf8(std::string_view bytes) noexcept;

}  // namespace thermoform::protocol
