#pragma once
// The one way to name an enum: next to the enum, a constexpr table of (value, name) pairs found by
// argument-dependent lookup, and two generic functions that read it.
//
//   enum class Signal { heater, pump };
//   constexpr std::array<base::EnumName<Signal>, 2> enum_names(Signal)
//   {
//     return {{{Signal::heater, "heater"}, {Signal::pump, "pump"}}};
//   }
//   base::name_of(Signal::pump) == "pump";  base::from_name<Signal>("pump") == Signal::pump

#include <optional>
#include <string_view>

namespace thermoform::base {

template <class Enum>
struct EnumName {
  Enum value;
  std::string_view name;
};

/// The name of `value` in its enum's table; "unknown" for a value the table does not list.
template <class Enum>
[[nodiscard]] constexpr std::string_view name_of(Enum value) noexcept
{
  for (const auto& entry : enum_names(Enum{})) {
    if (entry.value == value) {
      return entry.name;
    }
  }
  return "unknown";
}

/// The value named `name` (exact, case-sensitive), or nullopt.
template <class Enum>
[[nodiscard]] constexpr std::optional<Enum> from_name(std::string_view name) noexcept
{
  for (const auto& entry : enum_names(Enum{})) {
    if (entry.name == name) {
      return entry.value;
    }
  }
  return std::nullopt;
}

}  // namespace thermoform::base
