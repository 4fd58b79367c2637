#pragma once

#include <array>

#include "thermoform/base/enum_names.hpp"

namespace thermoform::drivers {

/// The named signals of a vacuum former (LinuxCNC-style pins). Each is bound in the device config to a
/// driver and an address; a signal the machine lacks is absent (MachineIo::has() is false), never faked.
enum class Signal {
  heater,             ///< output: heater relay, true = heating
  pump,               ///< output: vacuum pump relay, true = pumping
  clip_height_mm,     ///< input, analog: sheet clip height in mm (see ClipGeometry)
  container_present,  ///< input: the model container is in the machine
  estop,              ///< input: the e-stop is pressed (true = pressed, whatever the wiring polarity)
  sheet_temp_c,       ///< optional input, analog: sheet temperature in degrees C
  vacuum_kpa,         ///< optional input, analog: vacuum below ambient in kPa (0 = none, positive = suction)
};

/// All signals, in declaration order.
inline constexpr std::array<Signal, 7> all_signals{
    Signal::heater, Signal::pump,         Signal::clip_height_mm, Signal::container_present,
    Signal::estop,  Signal::sheet_temp_c, Signal::vacuum_kpa};

/// The config names of the signals, e.g. "clip_height_mm" (base::name_of, base::from_name).
constexpr std::array<base::EnumName<Signal>, 7> enum_names(Signal)
{
  using enum Signal;
  return {{{heater, "heater"},
           {pump, "pump"},
           {clip_height_mm, "clip_height_mm"},
           {container_present, "container_present"},
           {estop, "estop"},
           {sheet_temp_c, "sheet_temp_c"},
           {vacuum_kpa, "vacuum_kpa"}}};
}
/// True for heater and pump.
[[nodiscard]] constexpr bool is_output(Signal s) noexcept
{
  return s == Signal::heater || s == Signal::pump;
}
/// True for the signals every machine config must bind (all but sheet_temp_c and vacuum_kpa).
[[nodiscard]] constexpr bool is_required(Signal s) noexcept
{
  return s != Signal::sheet_temp_c && s != Signal::vacuum_kpa;
}
/// True for analog (double-valued) inputs.
[[nodiscard]] constexpr bool is_analog(Signal s) noexcept
{
  return s == Signal::clip_height_mm || s == Signal::sheet_temp_c || s == Signal::vacuum_kpa;
}

/// What clip_height_mm means. The sheet clip moves vertically by a hand crank. 0 mm is its lower stop:
/// the clip resting on the model container's rim (the working position, where the sheet seals the
/// container and the pump can draw vacuum). With the container removed, the same lower stop is the
/// heating position (Sec. 6.3: "remove the model container and lower the sheet clip"). Heights grow
/// upwards; above raised_min_mm the clip clears the container so it can be loaded or removed.
struct ClipGeometry {
  double down_max_mm = 2.0;     ///< at or below this the clip counts as down (heating/working position)
  double raised_min_mm = 60.0;  ///< at or above this the container can be loaded or removed
  double travel_mm = 120.0;     ///< top stop of the crank

  /// True if the clip is at its lower stop.
  [[nodiscard]] constexpr bool is_down(double clip_height_mm) const noexcept
  {
    return clip_height_mm <= down_max_mm;
  }
  /// True if the clip is high enough to load or remove the container.
  [[nodiscard]] constexpr bool is_raised(double clip_height_mm) const noexcept
  {
    return clip_height_mm >= raised_min_mm;
  }
};

}  // namespace thermoform::drivers
