#pragma once

#include <string_view>

namespace thermoform::base {

/// The project version this library was built as (semantic version, e.g. "0.1.0").
[[nodiscard]] std::string_view version() noexcept;

}  // namespace thermoform::base
