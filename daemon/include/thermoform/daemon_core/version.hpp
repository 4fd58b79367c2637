#pragma once

#include <string>
#include <string_view>

namespace thermoform::daemon_core {

/// The project version this library was built as (semantic version, e.g. "0.1.0").
[[nodiscard]] std::string_view version() noexcept;

/// One line naming the daemon and the versions of the components it was linked with.
/// Throws nothing; used by `thermoformd --version` and `server.info`.
[[nodiscard]] std::string version_banner();

}  // namespace thermoform::daemon_core
