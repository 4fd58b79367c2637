#include "thermoform/protocol/framing.hpp"

#include <cstdint>

namespace thermoform::protocol {

LineSplitter::LineSplitter(std::function<void(std::string_view)> on_line, std::function<void()> on_oversized,
                           std::size_t cap_bytes)
    : on_line_(std::move(on_line)), on_oversized_(std::move(on_oversized)), cap_bytes_(cap_bytes)
{
}

void LineSplitter::feed(std::string_view bytes)
{
  while (!bytes.empty()) {
    const auto newline = bytes.find('\n');
    const auto chunk = bytes.substr(0, newline);
    if (discarding_) {
      // Still inside an oversized line: drop bytes until its newline.
    } else if (buffer_.size() + chunk.size() > cap_bytes_ + (newline == std::string_view::npos ? 0 : 1)) {
      // +1 allows a "\r" before the newline of a line exactly at the cap.
      buffer_.clear();
      buffer_.shrink_to_fit();
      discarding_ = true;
      on_oversized_();
    } else {
      buffer_.append(chunk);
    }
    if (newline == std::string_view::npos) {
      return;
    }
    bytes.remove_prefix(newline + 1);
    if (discarding_) {
      discarding_ = false;
      continue;
    }
    std::string line;
    line.swap(buffer_);
    if (!line.empty() && line.back() == '\r') {
      line.pop_back();
    }
    if (line.size() > cap_bytes_) {
      on_oversized_();
      continue;
    }
    on_line_(line);
  }
}

bool is_valid_utf8(std::string_view bytes) noexcept
{
  std::size_t i = 0;
  const std::size_t n = bytes.size();
  while (i < n) {
    const auto c = static_cast<std::uint8_t>(bytes[i]);
    if (c < 0x80) {
      ++i;
      continue;
    }
    std::size_t length = 0;
    std::uint32_t code = 0;
    std::uint32_t minimum = 0;
    if ((c & 0xE0) == 0xC0) {
      length = 2;
      code = c & 0x1F;
      minimum = 0x80;
    } else if ((c & 0xF0) == 0xE0) {
      length = 3;
      code = c & 0x0F;
      minimum = 0x800;
    } else if ((c & 0xF8) == 0xF0) {
      length = 4;
      code = c & 0x07;
      minimum = 0x10000;
    } else {
      return false;
    }
    if (i + length > n) {
      return false;
    }
    for (std::size_t k = 1; k < length; ++k) {
      const auto continuation = static_cast<std::uint8_t>(bytes[i + k]);
      if ((continuation & 0xC0) != 0x80) {
        return false;
      }
      code = (code << 6) | (continuation & 0x3F);
    }
    if (code < minimum || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF)) {
      return false;
    }
    i += length;
  }
  return true;
}

}  // namespace thermoform::protocol
