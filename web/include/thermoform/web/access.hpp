#pragma once
// Who may use the dashboard: the token and Origin rules of thermoform-web (docs/web.md, "Security").

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace thermoform::web {

/// The name of the cookie that carries the token after the first page load with ?token=.
inline constexpr std::string_view token_cookie = "thermoform_token";

/// True for a loopback address literal or name: 127.0.0.0/8, ::1, "localhost".
[[nodiscard]] bool is_loopback(std::string_view host);

/// The token a request presents: "Authorization: Bearer T", the token cookie, or "token=T" in the
/// query of `target` (the first that is present), or nullopt.
[[nodiscard]] std::optional<std::string> presented_token(std::string_view authorization,
                                                         std::string_view cookie, std::string_view target);

/// Compares in time independent of where the strings differ. An empty `expected` matches nothing.
[[nodiscard]] bool token_matches(std::string_view expected, std::string_view presented) noexcept;

/// True when `origin` ("http://host:port") is the page's own origin (scheme http or https, host:port equal
/// to the request's Host header) or one of `extra_allowed`. An absent (empty) or "null" origin is refused.
[[nodiscard]] bool origin_allowed(std::string_view origin, std::string_view host,
                                  const std::vector<std::string>& extra_allowed);

/// 32 random bytes from the kernel as 64 hex digits. Throws std::runtime_error if none are available.
[[nodiscard]] std::string generate_token();

/// The first line of a token file (trailing whitespace removed). Throws std::runtime_error naming the
/// file when it cannot be read, is empty, or holds fewer than 16 characters.
[[nodiscard]] std::string read_token_file(const std::string& path);

}  // namespace thermoform::web
