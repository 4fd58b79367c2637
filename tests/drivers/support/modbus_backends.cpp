#include "modbus_backends.hpp"

#include <iostream>
#include <thread>

namespace thermoform::drivers::testing {

ModbusBackend::ModbusBackend(bool rtu, std::vector<std::string> extra_args, base::Duration watchdog,
                             double time_scale)
    : watchdog_(watchdog), time_scale_(time_scale)
{
  std::vector<std::string> args;
  if (rtu) {
    pty_ = std::make_unique<PtyPair>(dir_.path());
    args = {"--rtu", pty_->a(), "--baud", "115200"};
  } else {
    args = {"--tcp", "127.0.0.1:0"};
  }
  args.insert(args.end(), {"--operator", "none", "--time-scale", std::to_string(time_scale_)});
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  mockdev_ = std::make_unique<Mockdev>(dir_.path(), args);
  config_ = load_device_config(THERMOFORM_SOURCE_DIR "/config/devices/" +
                               std::string(rtu ? "modbus-rtu.json" : "modbus-tcp.json"));
  DeviceSpec& d = config_.devices.front();
  if (rtu) {
    d.serial_port = pty_->b();
    d.baud = 115200;
    d.parity = 'N';
  } else {
    d.port = mockdev_->port();
  }
  d.response_timeout = std::chrono::milliseconds(150);
  d.watchdog_timeout = watchdog_;
  d.reconnect_min = std::chrono::milliseconds(50);
  d.reconnect_max = std::chrono::milliseconds(400);
  io_ = open_machine(config_, clock_);
}

void ModbusBackend::elapse(base::Duration simulated)
{
  std::this_thread::sleep_for(std::chrono::duration_cast<base::Duration>(simulated / time_scale_));
}

std::unique_ptr<ContractBackend> make_modbus_backend(bool rtu)
{
  if (rtu && !find_program("socat")) {
    std::cerr << "skipping Modbus RTU: socat is not installed (apt-get install socat)\n";
    return nullptr;
  }
  return std::make_unique<ModbusBackend>(rtu);
}

}  // namespace thermoform::drivers::testing
