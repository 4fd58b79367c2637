#include "thermoform/web/access.hpp"

#include <arpa/inet.h>
#include <fmt/format.h>

#include <array>
#include <fstream>
#include <stdexcept>

#include "thermoform/web/files.hpp"

namespace thermoform::web {

bool is_loopback(std::string_view host)
{
  if (host == "localhost") {
    return true;
  }
  const std::string text(host);
  in_addr v4{};
  if (::inet_pton(AF_INET, text.c_str(), &v4) == 1) {
    return (ntohl(v4.s_addr) >> 24) == 127;
  }
  in6_addr v6{};
  if (::inet_pton(AF_INET6, text.c_str(), &v6) == 1) {
    return IN6_IS_ADDR_LOOPBACK(&v6) != 0;
  }
  return false;
}

namespace {

std::string_view trim(std::string_view s)
{
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) {
    s.remove_prefix(1);
  }
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\n')) {
    s.remove_suffix(1);
  }
  return s;
}

std::optional<std::string_view> cookie_value(std::string_view header, std::string_view name)
{
  while (!header.empty()) {
    const auto end = header.find(';');
    const auto pair = trim(header.substr(0, end));
    const auto eq = pair.find('=');
    if (eq != std::string_view::npos && pair.substr(0, eq) == name) {
      return pair.substr(eq + 1);
    }
    if (end == std::string_view::npos) {
      break;
    }
    header.remove_prefix(end + 1);
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> presented_token(std::string_view authorization, std::string_view cookie,
                                           std::string_view target)
{
  constexpr std::string_view bearer = "Bearer ";
  if (authorization.starts_with(bearer)) {
    return std::string(trim(authorization.substr(bearer.size())));
  }
  if (auto value = cookie_value(cookie, token_cookie)) {
    return std::string(*value);
  }
  if (auto value = query_value(target, "token")) {
    return std::string(*value);
  }
  return std::nullopt;
}

bool token_matches(std::string_view expected, std::string_view presented) noexcept
{
  if (expected.empty()) {
    return false;
  }
  // Compare every byte of the expected token whatever the presented one holds.
  unsigned difference = expected.size() == presented.size() ? 0U : 1U;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const char p = i < presented.size() ? presented[i] : '\0';
    difference |=
        static_cast<unsigned>(static_cast<unsigned char>(expected[i]) ^ static_cast<unsigned char>(p));
  }
  return difference == 0;
}

bool origin_allowed(std::string_view origin, std::string_view host,
                    const std::vector<std::string>& extra_allowed)
{
  if (origin.empty() || origin == "null") {
    return false;
  }
  for (const auto& allowed : extra_allowed) {
    if (origin == allowed) {
      return true;
    }
  }
  if (host.empty()) {
    return false;
  }
  for (std::string_view scheme : {"http://", "https://"}) {
    if (origin.starts_with(scheme) && origin.substr(scheme.size()) == host) {
      return true;
    }
  }
  return false;
}

std::string generate_token()
{
  std::ifstream random("/dev/urandom", std::ios::binary);
  std::array<unsigned char, 32> bytes{};
  if (!random.read(reinterpret_cast<char*>(bytes.data()), bytes.size())) {
    throw std::runtime_error("/dev/urandom: cannot read random bytes for the access token");
  }
  std::string out;
  for (const auto b : bytes) {
    out += fmt::format("{:02x}", b);
  }
  return out;
}

std::string read_token_file(const std::string& path)
{
  std::ifstream in(path);
  std::string line;
  if (!in || !std::getline(in, line)) {
    throw std::runtime_error(fmt::format("{}: cannot read the token file", path));
  }
  const auto token = std::string(trim(line));
  if (token.size() < 16) {
    throw std::runtime_error(fmt::format("{}: the token must be at least 16 characters", path));
  }
  for (const char c : token) {
    if (c <= ' ' || c == ';' || c == '&' || c == '%' || c == '"' || c > '~') {
      throw std::runtime_error(
          fmt::format("{}: the token may hold printable ASCII except space ; & % and \"", path));
    }
  }
  return token;
}

}  // namespace thermoform::web
