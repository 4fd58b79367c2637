#include <map>

#include "thermoform/drivers/gpio.hpp"
#include "thermoform/drivers/mock.hpp"

#include "bound_machine.hpp"
#include "register_device.hpp"

namespace thermoform::drivers {

namespace detail {
std::unique_ptr<Device> make_gpio_device(const DeviceSpec& spec, const base::Clock& clock,
                                         const GpioOpener& opener);
std::unique_ptr<Device> make_serial_clip_device(const DeviceSpec& spec, const base::Clock& clock);
}  // namespace detail

namespace {

class MockMachineImpl final : public MockMachine {
 public:
  MockMachineImpl(const DeviceConfig& config, const base::Clock& clock)
  {
    const DeviceSpec& spec = config.devices.front();
    former_ = std::make_unique<SimulatedFormer>(clock, spec.former, spec.operator_behaviour);
    auto transport = std::make_unique<detail::InProcessTransport>(*former_);
    transport_ = transport.get();
    std::map<std::string, std::unique_ptr<detail::Device>> devices;
    devices[spec.name] = std::make_unique<detail::RegisterDevice>(spec, std::move(transport), clock);
    machine_ = std::make_unique<detail::BoundMachine>(config, std::move(devices), clock);
  }
  Result<InputSnapshot> scan() override { return machine_->scan(); }
  Status set_heater(bool on) override { return machine_->set_heater(on); }
  Status set_pump(bool on) override { return machine_->set_pump(on); }
  Status arm_heater_pulse_limit(base::Duration limit) override
  {
    return machine_->arm_heater_pulse_limit(limit);
  }
  Status clear_latched_faults() override { return machine_->clear_latched_faults(); }
  Status all_off() override { return machine_->all_off(); }
  [[nodiscard]] ConnectionState connection() const override { return machine_->connection(); }
  [[nodiscard]] std::string describe() const override { return machine_->describe(); }
  [[nodiscard]] bool has(Signal signal) const override { return machine_->has(signal); }
  [[nodiscard]] bool has_device_safety() const override { return true; }
  [[nodiscard]] ClipGeometry clip_geometry() const override { return machine_->clip_geometry(); }
  void set_scan_interrupt(const std::atomic<bool>* flag) override { machine_->set_scan_interrupt(flag); }
  SimulatedFormer& former() override { return *former_; }
  void drop_link() override { transport_->set_link(false); }
  void restore_link() override { transport_->set_link(true); }
  void set_answering(bool answering) override { transport_->set_answering(answering); }

 private:
  // Destruction order: the machine (and its transport) before the former it points to.
  std::unique_ptr<SimulatedFormer> former_;
  detail::InProcessTransport* transport_ = nullptr;
  std::unique_ptr<detail::BoundMachine> machine_;
};

constexpr const char* default_mock_config = R"({
  "name": "mock former",
  "devices": { "sim": { "driver": "mock", "watchdog_timeout_ms": 1000 } },
  "signals": {
    "heater": { "device": "sim", "coil": 0 },
    "pump": { "device": "sim", "coil": 1 },
    "estop": { "device": "sim", "discrete_input": 0 },
    "container_present": { "device": "sim", "discrete_input": 1 },
    "clip_height_mm": { "device": "sim", "input_register": 0, "scale": 0.1 },
    "sheet_temp_c": { "device": "sim", "input_register": 3, "scale": 0.1, "signed": true, "absent_value": 32768 },
    "vacuum_kpa": { "device": "sim", "input_register": 4, "scale": 0.1 }
  }
})";

}  // namespace

std::unique_ptr<MockMachine> open_mock_machine(const DeviceConfig& config, const base::Clock& clock)
{
  if (config.devices.size() != 1 || config.devices.front().driver != DriverKind::mock) {
    throw base::JsonError(config.source, "devices",
                          "a mock machine needs exactly one device with driver \"mock\"");
  }
  return std::make_unique<MockMachineImpl>(config, clock);
}

std::unique_ptr<MockMachine> open_default_mock_machine(const base::Clock& clock, FormerParams params,
                                                       OperatorBehaviour behaviour)
{
  DeviceConfig config = parse_device_config(default_mock_config, "<default mock config>");
  config.devices.front().former = params;
  config.devices.front().operator_behaviour = behaviour;
  return open_mock_machine(config, clock);
}

std::unique_ptr<MachineIo> open_machine(const DeviceConfig& config, const base::Clock& clock)
{
  return open_machine(config, clock, GpioOpener(open_gpiod_lines));
}

std::unique_ptr<MachineIo> open_machine(const DeviceConfig& config, const base::Clock& clock,
                                        const GpioOpener& gpio_opener)
{
  for (const auto& d : config.devices) {
    if (d.driver == DriverKind::mock) {
      return open_mock_machine(config, clock);
    }
  }
  std::map<std::string, std::unique_ptr<detail::Device>> devices;
  for (const auto& d : config.devices) {
    switch (d.driver) {
      case DriverKind::modbus_tcp:
      case DriverKind::modbus_rtu:
        devices[d.name] =
            std::make_unique<detail::RegisterDevice>(d, detail::make_libmodbus_transport(d), clock);
        break;
      case DriverKind::gpio:
        devices[d.name] = detail::make_gpio_device(d, clock, gpio_opener);
        break;
      case DriverKind::serial_clip_sensor:
        devices[d.name] = detail::make_serial_clip_device(d, clock);
        break;
      case DriverKind::mock:
        break;
    }
  }
  return std::make_unique<detail::BoundMachine>(config, std::move(devices), clock);
}

}  // namespace thermoform::drivers
