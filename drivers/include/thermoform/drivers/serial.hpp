#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "thermoform/base/clock.hpp"
#include "thermoform/drivers/device_config.hpp"
#include "thermoform/drivers/machine_io.hpp"
#include "thermoform/drivers/result.hpp"

struct sp_port;  // libserialport

namespace thermoform::drivers {

/// A serial port the OS knows (for `thermoformctl ports`).
struct SerialPortInfo {
  std::string path;         ///< e.g. "/dev/ttyUSB0"
  std::string description;  ///< e.g. "FT232R USB UART"
  std::string transport;    ///< "native", "usb" or "bluetooth"
  std::optional<int> usb_vid, usb_pid;
};

/// Lists the serial ports with libserialport. Fails with io_error if the OS refuses.
[[nodiscard]] Result<std::vector<SerialPortInfo>> list_serial_ports();

/// One line of the clip-height sensor (docs/drivers.md): "H <mm>" with an optional NMEA-style checksum
/// "*HH" (two hex digits, XOR of every byte before the '*'), then "\n" or "\r\n". Example: "H 123.4*42".
/// Returns the height in mm, or nullopt with `problem` set (e.g. "checksum 2D expected 1F").
[[nodiscard]] std::optional<double> parse_clip_line(std::string_view line, std::string* problem);

/// The checksum of a line body, as two uppercase hex digits (for sensors and tests).
[[nodiscard]] std::string clip_line_checksum(std::string_view body);

/// The clip-height sensor on a serial port: reads its stream without blocking, keeps the latest valid
/// reading, reopens the port with backoff after an error. Not thread-safe.
class SerialClipSensor {
 public:
  /// `spec` is a serial_clip_sensor device; `clock` must outlive the sensor. Opens lazily.
  SerialClipSensor(const DeviceSpec& spec, const base::Clock& clock);
  ~SerialClipSensor();
  SerialClipSensor(const SerialClipSensor&) = delete;
  SerialClipSensor& operator=(const SerialClipSensor&) = delete;

  /// Reads whatever arrived; opens the port if needed. Fails on open/read errors (disconnected/io_error).
  Status poll();
  /// The latest valid height in mm; ErrorCode::stale if none arrived within stale_after (the message
  /// names the last bad line, if any).
  [[nodiscard]] Result<double> clip_height_mm() const;
  [[nodiscard]] ConnectionState connection() const { return state_; }
  /// "serial clip sensor /dev/ttyACM0".
  [[nodiscard]] std::string describe() const;
  /// Lines rejected so far (bad format or checksum).
  [[nodiscard]] int bad_lines() const { return bad_lines_; }

 private:
  void close_port();
  DeviceSpec spec_;
  const base::Clock& clock_;
  ::sp_port* port_ = nullptr;
  int pty_fd_ = -1;  ///< pseudo terminals, which libserialport cannot open
  ConnectionState state_ = ConnectionState::disconnected;
  base::TimePoint next_attempt_{};
  base::Duration backoff_;
  std::string partial_;
  std::optional<double> latest_mm_;
  base::TimePoint latest_at_{};
  std::string last_problem_;
  int bad_lines_ = 0;
};

}  // namespace thermoform::drivers
