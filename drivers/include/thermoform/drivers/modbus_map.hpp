#pragma once

#include <cstdint>

/// The default Modbus register map of the vacuum former's I/O module (docs/modbus.md). mockdev serves
/// it, config/devices/modbus-*.json bind the signals to it, and the Modbus driver uses the status and
/// safety registers directly.
namespace thermoform::drivers::modbus_map {

inline constexpr int default_unit_id = 1;

// Coils (read/write bits)
inline constexpr int coil_heater = 0;
inline constexpr int coil_pump = 1;
inline constexpr int coil_count = 2;

// Discrete inputs (read-only bits)
inline constexpr int input_estop_pressed = 0;
inline constexpr int input_container_present = 1;
inline constexpr int discrete_input_count = 2;

// Input registers (read-only words)
inline constexpr int register_clip_height = 0;   ///< 0.1 mm, 0 = clip down on the container
inline constexpr int register_heater_pulse = 1;  ///< on-time of the current heater pulse, 0.1 s
inline constexpr int register_status = 2;        ///< status bits below
inline constexpr int register_sheet_temp = 3;    ///< 0.1 degC as int16; 0x8000 = no sensor
inline constexpr int register_vacuum = 4;        ///< extension: 0.1 kPa below ambient; 0x8000 = none
inline constexpr int input_register_count = 5;

inline constexpr std::uint16_t status_watchdog_tripped = 1U << 0U;
inline constexpr std::uint16_t status_pulse_limit_reached = 1U << 1U;
inline constexpr std::uint16_t no_sensor = 0x8000;

// Holding registers (read/write words)
inline constexpr int holding_watchdog_timeout_ms = 0;  ///< 0 = off
inline constexpr int holding_heater_pulse_limit = 1;   ///< 0.1 s, 0 = none
inline constexpr int holding_clear_status = 2;         ///< write 1 to clear the status bits
inline constexpr int holding_register_count = 3;

}  // namespace thermoform::drivers::modbus_map
