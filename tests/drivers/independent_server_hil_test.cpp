// The project's Modbus driver against a second implementation of the documented map: a pymodbus
// server (Debian's python3-pymodbus, tests/drivers/support/independent_modbus_server.py), so neither
// side of the protocol is only tested against itself.
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include <gtest/gtest.h>

#include "thermoform/drivers/device_config.hpp"
#include "thermoform/drivers/machine_io.hpp"

#include "support/process.hpp"

namespace thermoform::drivers::testing {
namespace {

using namespace std::chrono_literals;

constexpr const char* kDebianPython = "/usr/bin/python3";

bool pymodbus_available()
{
  return std::system((std::string(kDebianPython) + " -c 'import pymodbus.server' 2>/dev/null").c_str()) == 0;
}

class IndependentServer : public ::testing::Test {
 protected:
  void SetUp() override
  {
    if (!pymodbus_available()) {
      GTEST_SKIP() << "python3-pymodbus is not installed (tools/install-deps installs it)";
    }
    std::ofstream(dir_.path() / "state.json") << R"({"estop": 0, "container": 1, "clip_0p1mm": 1234,
                                                     "temp_0p1c": 215})";
    server_.emplace(std::vector<std::string>{
        kDebianPython, THERMOFORM_SOURCE_DIR "/tests/drivers/support/independent_modbus_server.py",
        (dir_.path() / "state.json").string(), log_path().string()});
    const auto port_line = server_->wait_for_line("", 10s);
    ASSERT_TRUE(port_line) << "the server did not start: " << server_->output();
    config_ = load_device_config(THERMOFORM_SOURCE_DIR "/config/devices/modbus-tcp.json");
    DeviceSpec& d = config_.devices.front();
    d.port = std::stoi(*port_line);
    d.response_timeout = 500ms;
    d.watchdog_timeout = 1500ms;
    d.reconnect_min = 50ms;
    d.reconnect_max = 400ms;
    // The server binds after printing its port: wait until a scan gets through.
    io_ = open_machine(config_, clock_);
    for (int attempt = 0; attempt < 50; ++attempt) {
      if (io_->scan().ok()) {
        return;
      }
      std::this_thread::sleep_for(100ms);
    }
    FAIL() << "no scan got through to the independent server: " << server_->output();
  }

  [[nodiscard]] std::filesystem::path log_path() const { return dir_.path() / "writes.jsonl"; }

  [[nodiscard]] std::vector<nlohmann::json> writes() const
  {
    std::vector<nlohmann::json> out;
    std::ifstream in(log_path());
    for (std::string line; std::getline(in, line);) {
      out.push_back(nlohmann::json::parse(line));
    }
    return out;
  }

  [[nodiscard]] bool wrote(const std::string& table, int address, int value) const
  {
    for (const nlohmann::json& w : writes()) {
      if (w["table"] == table && w["address"] == address && w["values"].front() == value) {
        return true;
      }
    }
    return false;
  }

  TempDir dir_;
  std::optional<Subprocess> server_;
  DeviceConfig config_;
  base::SteadyClock clock_;
  std::unique_ptr<MachineIo> io_;
};

TEST_F(IndependentServer, ScanReadsEveryInputOfTheMapInItsUnits)
{
  const auto s = io_->scan();
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_DOUBLE_EQ(s->clip_height_mm, 123.4);
  EXPECT_TRUE(s->container_present);
  EXPECT_FALSE(s->estop_pressed);
  ASSERT_TRUE(s->sheet_temp_c.has_value());
  EXPECT_DOUBLE_EQ(*s->sheet_temp_c, 21.5);
  EXPECT_FALSE(s->heater_on);
  EXPECT_FALSE(s->pump_on);
  EXPECT_FALSE(s->watchdog_tripped);
  EXPECT_FALSE(s->pulse_limit_reached);
}

TEST_F(IndependentServer, ConnectArmsTheDeviceWatchdog)
{
  EXPECT_TRUE(wrote("holding", 0, 1500)) << "writes seen: " << nlohmann::json(writes()).dump();
}

TEST_F(IndependentServer, OutputsAreCoilWritesAndReadBack)
{
  ASSERT_TRUE(io_->set_heater(true).ok());
  ASSERT_TRUE(io_->set_pump(true).ok());
  EXPECT_TRUE(wrote("coil", 0, 1));
  EXPECT_TRUE(wrote("coil", 1, 1));
  auto s = io_->scan();
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_TRUE(s->heater_on);
  EXPECT_TRUE(s->pump_on);
  ASSERT_TRUE(io_->set_heater(false).ok());
  EXPECT_TRUE(wrote("coil", 0, 0));
  s = io_->scan();
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_FALSE(s->heater_on);
}

TEST_F(IndependentServer, PulseLimitIsWrittenInTenthsOfASecond)
{
  ASSERT_TRUE(io_->arm_heater_pulse_limit(2500ms).ok());
  EXPECT_TRUE(wrote("holding", 1, 25)) << "writes seen: " << nlohmann::json(writes()).dump();
}

TEST_F(IndependentServer, AnAddressOutsideTheServersMapIsAnErrorNamingIt)
{
  // The independent server has input registers 0..4: a vacuum sensor bound at 5 leaves its map, and
  // the scan must fail naming exception 2, not read a silent 0.
  DeviceConfig config = config_;
  SignalBinding vacuum;
  vacuum.signal = Signal::vacuum_kpa;
  vacuum.device = config.devices.front().name;
  vacuum.kind = BindingKind::input_register;
  vacuum.address = 5;
  vacuum.scale = 0.1;
  config.signals.push_back(vacuum);
  auto io = open_machine(config, clock_);
  const auto s = io->scan();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("exception 2"), std::string::npos) << s.error().message;
}

}  // namespace
}  // namespace thermoform::drivers::testing
