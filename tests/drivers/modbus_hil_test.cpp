// Device-side safety, error surfacing and reconnects over real Modbus against thermoform-mockdev.
#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <thread>

#include <gtest/gtest.h>

#include "support/modbus_backends.hpp"

namespace thermoform::drivers::testing {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

std::vector<nlohmann::json> read_record(const std::filesystem::path& path)
{
  std::vector<nlohmann::json> events;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    events.push_back(nlohmann::json::parse(line));
  }
  return events;
}

const nlohmann::json* find_event(const std::vector<nlohmann::json>& events, const std::string& name,
                                 double value)
{
  for (const auto& e : events) {
    if (e["name"] == name && e["value"].get<double>() == value) {
      return &e;
    }
  }
  return nullptr;
}

double now_ms()
{
  return std::chrono::duration<double, std::milli>(Clock::now().time_since_epoch()).count();
}

int next_record_number = 0;

/// Real-time mockdev (time scale 1) with a record file, over TCP.
class RealTime : public ::testing::Test {
 protected:
  void start(base::Duration watchdog, std::vector<std::string> extra = {})
  {
    record_ =
        std::filesystem::temp_directory_path() / ("thermoform-record-" + std::to_string(getpid()) + "-" +
                                                  std::to_string(next_record_number++) + ".jsonl");
    extra.insert(extra.end(), {"--record", record_.string()});
    backend_ = std::make_unique<ModbusBackend>(false, extra, watchdog, 1.0);
  }
  void TearDown() override
  {
    backend_.reset();
    std::filesystem::remove(record_);
  }
  MachineIo& io() { return backend_->io(); }
  std::unique_ptr<ModbusBackend> backend_;
  std::filesystem::path record_;
};

TEST_F(RealTime, WatchdogCutsTheHeaterWithinItsTimeoutAfterTheHostStopsPolling)
{
  start(300ms);
  ASSERT_TRUE(io().scan().ok());
  ASSERT_TRUE(io().set_heater(true).ok());
  for (int i = 0; i < 10; ++i) {  // polled every 50 ms for 0.5 s: no trip
    std::this_thread::sleep_for(50ms);
    auto s = io().scan();
    ASSERT_TRUE(s.ok()) << s.error().message;
    ASSERT_TRUE(s->heater_on);
  }
  double last_poll_ms = now_ms();
  // The host falls silent. Watch the relay through the control socket, which is not a Modbus request
  // and so does not feed the watchdog.
  double seen_off_ms = -1;
  for (auto end = Clock::now() + 600ms; Clock::now() < end && seen_off_ms < 0;) {
    auto state = nlohmann::json::parse(backend_->control("state"));
    if (state["heater_relay"] == false) {
      seen_off_ms = now_ms();
    }
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_GT(seen_off_ms, 0) << "the heater was never cut";
  EXPECT_LT(seen_off_ms - last_poll_ms, 300.0 + 30.0);
  auto events = read_record(record_);
  const auto* off = find_event(events, "heater", 0);
  ASSERT_NE(off, nullptr) << "the cut is not in the record";
  EXPECT_EQ((*off)["detail"], "watchdog");
  double cut_after_ms = (*off)["t_ms"].get<double>() - last_poll_ms;
  // The device's last request came just before the test's clock read: the cut is at most 300 ms later.
  EXPECT_GT(cut_after_ms, 300.0 - 50.0);
  EXPECT_LE(cut_after_ms, 300.0 + 1.0);
  auto s = io().scan();
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_FALSE(s->heater_on);
  EXPECT_TRUE(s->watchdog_tripped);
}

TEST_F(RealTime, PulseLimitCutsTheHeaterWhileTheHostKeepsItOn)
{
  start(1000ms);
  ASSERT_TRUE(io().scan().ok());
  ASSERT_TRUE(io().arm_heater_pulse_limit(500ms).ok());
  ASSERT_TRUE(io().set_heater(true).ok());
  int refused = 0;
  for (auto end = Clock::now() + 900ms; Clock::now() < end;) {
    // The host insists: "on" every scan. After the cut the device refuses.
    auto st = io().set_heater(true);
    refused += st.ok() ? 0 : 1;
    ASSERT_TRUE(io().scan().ok());
    std::this_thread::sleep_for(20ms);
  }
  EXPECT_GT(refused, 0);
  auto events = read_record(record_);
  const auto* on = find_event(events, "heater", 1);
  const auto* off = find_event(events, "heater", 0);
  ASSERT_NE(on, nullptr);
  ASSERT_NE(off, nullptr);
  EXPECT_EQ((*off)["detail"], "pulse_limit");
  double pulse_ms = (*off)["t_ms"].get<double>() - (*on)["t_ms"].get<double>();
  EXPECT_NEAR(pulse_ms, 500.0, 10.0);
  int ons = 0;
  for (const auto& e : events) {
    ons += e["name"] == "heater" && e["value"] == 1 ? 1 : 0;
  }
  EXPECT_EQ(ons, 1) << "the heater came back on after the cut";
  auto s = io().scan();
  ASSERT_TRUE(s.ok());
  EXPECT_TRUE(s->pulse_limit_reached);
  EXPECT_FALSE(s->heater_on);
}

TEST(ModbusErrors, ExceptionReplyNamesDeviceAddressAndException)
{
  ModbusBackend b(false);
  ASSERT_TRUE(b.io().scan().ok());
  ASSERT_EQ(b.control("exception 2"), "ok");
  auto st = b.io().set_heater(true);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().message, "modbus tcp 127.0.0.1:" + std::to_string(b.mockdev().port()) +
                                    " unit 1: coil 0 (heater): exception 2 ILLEGAL DATA ADDRESS");
  EXPECT_EQ(b.io().connection(), ConnectionState::connected);  // an exception is an answer
  ASSERT_EQ(b.control("exception 6"), "ok");
  auto r = b.io().scan();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("exception 6 SERVER DEVICE BUSY"), std::string::npos) << r.error().message;
  ASSERT_EQ(b.control("exception 0"), "ok");
  EXPECT_TRUE(b.io().scan().ok());
}

void expect_reconnects(ModbusBackend& b)
{
  EXPECT_EQ(b.io().connection(), ConnectionState::reconnecting);
  auto deadline = Clock::now() + 3s;
  Result<InputSnapshot> r = b.io().scan();
  while (!r.ok() && Clock::now() < deadline) {
    std::this_thread::sleep_for(20ms);
    r = b.io().scan();
  }
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(b.io().connection(), ConnectionState::connected);
}

TEST(ModbusErrors, DroppedConnectionIsDisconnectedAndTheDriverReconnects)
{
  for (bool rtu : {false, true}) {
    SCOPED_TRACE(rtu ? "rtu" : "tcp");
    if (rtu && !find_program("socat")) {
      GTEST_SKIP() << "socat is not installed";
    }
    ModbusBackend b(rtu);
    ASSERT_TRUE(b.io().scan().ok());
    ASSERT_EQ(b.control("drop-connection"), "ok");
    std::this_thread::sleep_for(20ms);
    auto r = b.io().scan();
    ASSERT_FALSE(r.ok());
    // TCP sees the reset; RTU (no connection to lose) sees the silence of the line.
    EXPECT_EQ(r.error().code, rtu ? ErrorCode::timeout : ErrorCode::disconnected) << r.error().message;
    expect_reconnects(b);
  }
}

TEST(ModbusErrors, StopAnsweringIsATimeoutNotAHang)
{
  for (bool rtu : {false, true}) {
    SCOPED_TRACE(rtu ? "rtu" : "tcp");
    if (rtu && !find_program("socat")) {
      GTEST_SKIP() << "socat is not installed";
    }
    ModbusBackend b(rtu);
    ASSERT_TRUE(b.io().scan().ok());
    ASSERT_EQ(b.control("stop-answering on"), "ok");
    auto t0 = Clock::now();
    auto r = b.io().scan();
    auto took = Clock::now() - t0;
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code, ErrorCode::timeout);
    EXPECT_NE(r.error().message.find("no reply within the response timeout"), std::string::npos)
        << r.error().message;
    EXPECT_LT(took, 1s);
    ASSERT_EQ(b.control("stop-answering off"), "ok");
    expect_reconnects(b);
  }
}

TEST(ModbusErrors, DelayedRepliesTimeOutOnlyBeyondTheResponseTimeout)
{
  ModbusBackend b(false);
  ASSERT_TRUE(b.io().scan().ok());
  ASSERT_EQ(b.control("delay-replies 20"), "ok");
  EXPECT_TRUE(b.io().scan().ok());
  ASSERT_EQ(b.control("delay-replies 300"), "ok");
  auto r = b.io().scan();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::timeout);
  ASSERT_EQ(b.control("delay-replies 0"), "ok");
  expect_reconnects(b);
}

TEST(ModbusErrors, NobodyListeningFailsFastAsDisconnected)
{
  DeviceConfig c = load_device_config(THERMOFORM_SOURCE_DIR "/config/devices/modbus-tcp.json");
  {
    // A port that was just free: bind mockdev on 0, note the port, stop it.
    TempDir dir;
    Mockdev m(dir.path(), {"--tcp", "127.0.0.1:0"});
    c.devices[0].port = m.port();
    m.process().stop();
  }
  base::SteadyClock clock;
  auto io = open_machine(c, clock);
  auto t0 = Clock::now();
  auto r = io->scan();
  ASSERT_FALSE(r.ok());
  EXPECT_LT(Clock::now() - t0, 1s);
  EXPECT_EQ(r.error().code, ErrorCode::disconnected);
  EXPECT_NE(r.error().message.find("connect: Connection refused"), std::string::npos) << r.error().message;
  EXPECT_EQ(io->connection(), ConnectionState::reconnecting);
  auto again = io->set_pump(false);
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.error().message.find("next reconnect attempt"), std::string::npos) << again.error().message;
}

TEST(ModbusErrors, RtuDeviceThatDoesNotExistIsAnError)
{
  DeviceConfig c = load_device_config(THERMOFORM_SOURCE_DIR "/config/devices/modbus-rtu.json");
  c.devices[0].serial_port = "/nonexistent/ttyUSB9";
  base::SteadyClock clock;
  auto io = open_machine(c, clock);
  auto r = io->scan();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().device, "modbus rtu /nonexistent/ttyUSB9 unit 1");
  EXPECT_EQ(r.error().code, ErrorCode::disconnected);
}

// ---- mockdev itself ----

std::string mbpoll(const std::vector<std::string>& args)
{
  std::vector<std::string> argv{*find_program("mbpoll")};
  argv.insert(argv.end(), args.begin(), args.end());
  Subprocess p(argv);
  EXPECT_TRUE(p.wait_exit(5s).has_value()) << "mbpoll hung";
  return p.output();
}

std::vector<int> mbpoll_values(const std::string& output)
{
  std::vector<int> values;
  std::regex re(R"(\[(\d+)\]:\s+(-?\d+))");
  for (auto it = std::sregex_iterator(output.begin(), output.end(), re); it != std::sregex_iterator(); ++it) {
    values.push_back(std::stoi((*it)[2]));
  }
  return values;
}

TEST(Mockdev, AnIndependentClientReadsTheRegisterMap)
{
  if (!find_program("mbpoll")) {
    GTEST_SKIP() << "mbpoll is not installed (apt-get install mbpoll)";
  }
  TempDir dir;
  Mockdev m(dir.path(), {"--tcp", "127.0.0.1:0", "--operator", "none", "--container"});
  ASSERT_EQ(m.control("jump-clip 42.5"), "ok");
  std::string port = std::to_string(m.port());
  // mbpoll counts references from 1: -r 1 is address 0. -t 3: input registers, -t 1: discrete inputs.
  auto regs = mbpoll_values(
      mbpoll({"-m", "tcp", "-p", port, "-a", "1", "-t", "3", "-r", "1", "-c", "4", "-1", "127.0.0.1"}));
  ASSERT_EQ(regs.size(), 4U);
  EXPECT_EQ(regs[0], 425);  // 0.1 mm
  EXPECT_EQ(regs[1], 0);    // no pulse
  EXPECT_EQ(regs[2], 0);    // status
  EXPECT_EQ(regs[3], 200);  // 20.0 C
  auto inputs = mbpoll_values(
      mbpoll({"-m", "tcp", "-p", port, "-a", "1", "-t", "1", "-r", "1", "-c", "2", "-1", "127.0.0.1"}));
  ASSERT_EQ(inputs.size(), 2U);
  EXPECT_EQ(inputs[0], 0);  // e-stop released
  EXPECT_EQ(inputs[1], 1);  // container present
  // Write the pulse limit (holding 1) and the heater coil (coil 0), then read them back.
  mbpoll({"-m", "tcp", "-p", port, "-a", "1", "-t", "4", "-r", "2", "-1", "127.0.0.1", "3000"});
  mbpoll({"-m", "tcp", "-p", port, "-a", "1", "-t", "0", "-r", "1", "-1", "127.0.0.1", "1"});
  auto state = nlohmann::json::parse(m.control("state"));
  EXPECT_EQ(state["heater"], true);
  EXPECT_DOUBLE_EQ(state["pulse_limit_s"].get<double>(), 300.0);
  auto holding = mbpoll_values(
      mbpoll({"-m", "tcp", "-p", port, "-a", "1", "-t", "4", "-r", "1", "-c", "3", "-1", "127.0.0.1"}));
  ASSERT_EQ(holding.size(), 3U);
  EXPECT_EQ(holding[1], 3000);
  // Out of the map: an exception, by name.
  std::string out =
      mbpoll({"-m", "tcp", "-p", port, "-a", "1", "-t", "3", "-r", "9", "-c", "1", "-1", "127.0.0.1"});
  EXPECT_NE(out.find("Illegal data address"), std::string::npos) << out;
}

TEST(Mockdev, BadCommandLinesFailWithAMessage)
{
  struct Case {
    std::vector<std::string> args;
    std::string expected;
  };
  std::vector<Case> cases = {
      {{}, "one of --tcp HOST:PORT or --rtu DEVICE is required"},
      {{"--tcp", "localhost"}, "--tcp localhost: expected HOST:PORT"},
      {{"--tcp", "127.0.0.1:99999"}, "bad port"},
      {{"--rtu", "/nonexistent/tty"}, "--rtu /nonexistent/tty: cannot open"},
      {{"--tcp", "127.0.0.1:0", "--fault", "estop maybe"}, "error: estop: expected on or off"},
      {{"--tcp", "127.0.0.1:0", "--operator", "lazy"}, "--operator"},
      {{"--tcp", "127.0.0.1:0", "--rtu", "/dev/null"}, "excludes"},
  };
  for (const auto& c : cases) {
    std::vector<std::string> argv{mockdev_path()};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    Subprocess p(argv);
    auto code = p.wait_exit(5s);
    ASSERT_TRUE(code.has_value()) << "mockdev hung on: " << c.expected;
    EXPECT_NE(*code, 0);
    EXPECT_NE(p.output().find(c.expected), std::string::npos) << p.output();
  }
}

TEST(Mockdev, ControlSocketRejectsBadCommandsAndSigtermStopsCleanly)
{
  TempDir dir;
  Mockdev m(dir.path(), {"--tcp", "127.0.0.1:0"});
  EXPECT_EQ(m.control("fly"), "error: unknown command \"fly\"");
  EXPECT_EQ(m.control("delay-replies soon"), "error: delay-replies: \"soon\" is not a number of ms");
  EXPECT_EQ(m.control("stop-answering perhaps"), "error: stop-answering: expected on or off");
  EXPECT_EQ(m.control("jump-clip"), "error: jump-clip: \"\" is not a height in mm");
  EXPECT_EQ(m.control("operator prepare_heating"), "ok");
  EXPECT_EQ(m.process().stop(), 0);
  EXPECT_NE(m.process().output().find("thermoform-mockdev: stopped"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(m.control_path()));
}

TEST(Mockdev, RecordsOperatorAndInputEventsWithTimestamps)
{
  TempDir dir;
  auto record = dir.path() / "rec.jsonl";
  Mockdev m(dir.path(), {"--tcp", "127.0.0.1:0", "--operator", "none", "--time-scale", "20",
                         "--reaction-seconds", "0.5", "--record", record.string()});
  ASSERT_EQ(m.control("operator raise_clip_load_container_lower_clip"), "ok");
  std::this_thread::sleep_for(400ms);  // 8 s simulated: 0.5 + 0.8 + 2 + 0.8 = 4.1 s
  auto events = read_record(record);
  const auto* loaded = find_event(events, "container_present", 1);
  const auto* down = find_event(events, "clip_height_mm", 0);
  ASSERT_NE(loaded, nullptr);
  ASSERT_NE(down, nullptr);
  EXPECT_NEAR((*down)["sim_s"].get<double>() - (*loaded)["sim_s"].get<double>(), 0.8, 0.002);
  EXPECT_NEAR((*down)["t_ms"].get<double>() - (*loaded)["t_ms"].get<double>(), 40.0, 0.1);  // 0.8 s / 20
}

}  // namespace
}  // namespace thermoform::drivers::testing
