// thermoform-mockdev against clients that are not the project's driver: mbpoll (Debian's Modbus master,
// one request per call, as a user integrating their own HMI would poll) over TCP and over RTU on a socat
// pty pair, and hand-built Modbus TCP frames for what mbpoll cannot send. Every read must answer the
// device's state at the moment of the request, for any start address and count (docs/modbus.md).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <map>
#include <memory>
#include <regex>
#include <thread>

#include <gtest/gtest.h>

#include "thermoform/drivers/modbus_map.hpp"

#include "support/process.hpp"

namespace thermoform::drivers::testing {
namespace {

namespace mm = modbus_map;
using namespace std::chrono_literals;

/// One mbpoll call: its exit status, the values it printed by address, and its output.
struct Poll {
  int status = -1;
  std::map<int, long> values;
  std::string output;
};

enum class Table { coils, discrete_inputs, input_registers, holding_registers };

std::string mbpoll_type(Table t)
{
  switch (t) {
    case Table::coils:
      return "0";
    case Table::discrete_inputs:
      return "1";
    case Table::input_registers:
      return "3:hex";
    case Table::holding_registers:
      return "4:hex";
  }
  return "";
}

class Conformance : public ::testing::TestWithParam<bool> {
 protected:
  void SetUp() override
  {
    if (!find_program("mbpoll")) {
      GTEST_SKIP() << "mbpoll is not installed (tools/install-deps)";
    }
    rtu_ = GetParam();
    std::vector<std::string> args;
    if (rtu_) {
      if (!find_program("socat")) {
        GTEST_SKIP() << "socat is not installed (tools/install-deps)";
      }
      pty_ = std::make_unique<PtyPair>(dir_.path());
      args = {"--rtu", pty_->a(), "--baud", "19200"};
    } else {
      args = {"--tcp", "127.0.0.1:0"};
    }
    args.insert(args.end(), {"--operator", "none"});
    mockdev_ = std::make_unique<Mockdev>(dir_.path(), args);
  }

  /// Reads `count` values of `table` from the 0-based `address` in one request.
  Poll read(Table table, int address, int count) { return call(table, address, count, {}); }
  /// Writes `values` from `address` (one value: FC 05 / 06, several: FC 15 / 16).
  Poll write(Table table, int address, const std::vector<int>& values)
  {
    return call(table, address, 0, values);
  }

  Poll call(Table table, int address, int count, const std::vector<int>& values)
  {
    std::string command =
        "mbpoll -1 -0 -a 1 -o 1 -t " + mbpoll_type(table) + " -r " + std::to_string(address);
    if (values.empty()) {
      command += " -c " + std::to_string(count);
    }
    command += rtu_ ? " -m rtu -b 19200 -P none " + pty_->b()
                    : " -m tcp -p " + std::to_string(mockdev_->port()) + " 127.0.0.1";
    for (int v : values) {
      command += " " + std::to_string(v);
    }
    Poll poll;
    FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
    std::array<char, 512> buffer{};
    while (pipe != nullptr && std::fgets(buffer.data(), buffer.size(), pipe) != nullptr) {
      poll.output += buffer.data();
    }
    const int status = pipe != nullptr ? ::pclose(pipe) : -1;
    poll.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    static const std::regex value(R"(\[(\d+)\]:\s+(0x[0-9A-Fa-f]+|-?\d+))");
    for (std::sregex_iterator it(poll.output.begin(), poll.output.end(), value), end; it != end; ++it) {
      poll.values[std::stoi((*it)[1])] = std::stol((*it)[2], nullptr, 0);
    }
    return poll;
  }

  /// The value at `address` of a single read, failing the test if the read fails.
  long read_one(Table table, int address)
  {
    auto p = read(table, address, 1);
    EXPECT_EQ(p.status, 0) << p.output;
    EXPECT_EQ(p.values.count(address), 1U) << p.output;
    return p.values.count(address) != 0 ? p.values[address] : -1;
  }

  void expect_exception(const Poll& p, const std::string& message)
  {
    EXPECT_NE(p.status, 0) << p.output;
    EXPECT_NE(p.output.find(message), std::string::npos) << "expected \"" << message << "\" in: " << p.output;
  }

  bool rtu_ = false;
  TempDir dir_;
  std::unique_ptr<PtyPair> pty_;
  std::unique_ptr<Mockdev> mockdev_;
};

TEST_P(Conformance, TheFirstRequestAfterStartAnswersTheCurrentState)
{
  // 20.0 C ambient: the very first request after start reads it, not a zero from before.
  EXPECT_EQ(read_one(Table::input_registers, mm::register_sheet_temp), 200);
  ASSERT_EQ(mockdev_->control("jump-clip 12.5"), "ok");
  EXPECT_EQ(read_one(Table::input_registers, mm::register_clip_height), 125);
  ASSERT_EQ(mockdev_->control("estop on"), "ok");
  EXPECT_EQ(read_one(Table::discrete_inputs, mm::input_estop_pressed), 1);
  ASSERT_EQ(mockdev_->control("estop off"), "ok");
  EXPECT_EQ(read_one(Table::discrete_inputs, mm::input_estop_pressed), 0);
  ASSERT_EQ(mockdev_->control("container in"), "ok");
  EXPECT_EQ(read_one(Table::discrete_inputs, mm::input_container_present), 1);
}

TEST_P(Conformance, TheWatchdogBitReadsOnTheFirstRequestAfterTheCut)
{
  ASSERT_EQ(write(Table::holding_registers, mm::holding_watchdog_timeout_ms, {200}).status, 0);
  auto on = write(Table::coils, mm::coil_heater, {1});
  ASSERT_EQ(on.status, 0) << on.output;
  std::this_thread::sleep_for(500ms);  // nobody polls: the device cuts the heater
  EXPECT_EQ(read_one(Table::input_registers, mm::register_status), mm::status_watchdog_tripped)
      << "the status register read alone, first request after the cut";
  EXPECT_EQ(read_one(Table::coils, mm::coil_heater), 0);
  // The latch refuses the heater until the status is cleared (exception 4, device failure).
  expect_exception(write(Table::coils, mm::coil_heater, {1}), "Slave device or server failure");
  ASSERT_EQ(write(Table::holding_registers, mm::holding_clear_status, {1}).status, 0);
  EXPECT_EQ(read_one(Table::input_registers, mm::register_status), 0);
}

TEST_P(Conformance, EveryAddressSinglyAndInBlocksAtTheBoundaries)
{
  ASSERT_EQ(mockdev_->control("jump-clip 33.3"), "ok");
  ASSERT_EQ(mockdev_->control("container in"), "ok");
  ASSERT_EQ(write(Table::coils, mm::coil_pump, {1}).status, 0);
  ASSERT_EQ(write(Table::holding_registers, mm::holding_watchdog_timeout_ms, {1500, 42}).status, 0);
  const std::vector<std::pair<Table, int>> tables{{Table::coils, mm::coil_count},
                                                  {Table::discrete_inputs, mm::discrete_input_count},
                                                  {Table::input_registers, mm::input_register_count},
                                                  {Table::holding_registers, mm::holding_register_count}};
  for (const auto& [table, size] : tables) {
    SCOPED_TRACE("table " + mbpoll_type(table));
    auto whole = read(table, 0, size);
    ASSERT_EQ(whole.status, 0) << whole.output;
    ASSERT_EQ(whole.values.size(), static_cast<std::size_t>(size)) << whole.output;
    for (int first = 0; first < size; ++first) {
      for (int count = 1; first + count <= size; ++count) {
        auto block = read(table, first, count);
        ASSERT_EQ(block.status, 0) << block.output;
        for (int a = first; a < first + count; ++a) {
          EXPECT_EQ(block.values[a], whole.values[a])
              << "address " << a << " in a read of " << count << " from " << first;
        }
      }
      expect_exception(read(table, first, size - first + 1), "Illegal data address");
    }
    expect_exception(read(table, size, 1), "Illegal data address");
  }
  auto coils = read(Table::coils, 0, 2);
  EXPECT_EQ(coils.values[mm::coil_heater], 0);
  EXPECT_EQ(coils.values[mm::coil_pump], 1);
  auto inputs = read(Table::discrete_inputs, 0, 2);
  EXPECT_EQ(inputs.values[mm::input_estop_pressed], 0);
  EXPECT_EQ(inputs.values[mm::input_container_present], 1);
  auto registers = read(Table::input_registers, 0, mm::input_register_count);
  EXPECT_EQ(registers.values[mm::register_clip_height], 333);
  EXPECT_EQ(registers.values[mm::register_heater_pulse], 0);
  EXPECT_EQ(registers.values[mm::register_status], 0);
  EXPECT_EQ(registers.values[mm::register_sheet_temp], 200);
  auto holding = read(Table::holding_registers, 0, mm::holding_register_count);
  EXPECT_EQ(holding.values[mm::holding_watchdog_timeout_ms], 1500);
  EXPECT_EQ(holding.values[mm::holding_heater_pulse_limit], 42);
  EXPECT_EQ(holding.values[mm::holding_clear_status], 0);
}

TEST_P(Conformance, WritesSinglyAndInBlocksWithTheirExceptions)
{
  // FC 05 and 15.
  ASSERT_EQ(write(Table::coils, mm::coil_pump, {1}).status, 0);
  EXPECT_EQ(read_one(Table::coils, mm::coil_pump), 1);
  ASSERT_EQ(write(Table::coils, 0, {0, 0}).status, 0);
  EXPECT_EQ(read_one(Table::coils, mm::coil_pump), 0);
  expect_exception(write(Table::coils, mm::coil_count, {1}), "Illegal data address");
  expect_exception(write(Table::coils, mm::coil_pump, {1, 1}), "Illegal data address");
  EXPECT_EQ(read_one(Table::coils, mm::coil_pump), 0) << "a block that leaves the table writes nothing";
  // FC 06 and 16.
  ASSERT_EQ(write(Table::holding_registers, mm::holding_heater_pulse_limit, {25}).status, 0);
  EXPECT_EQ(read_one(Table::holding_registers, mm::holding_heater_pulse_limit), 25);
  ASSERT_EQ(write(Table::holding_registers, 0, {700, 30}).status, 0);
  EXPECT_EQ(read_one(Table::holding_registers, 0), 700);
  EXPECT_EQ(read_one(Table::holding_registers, 1), 30);
  expect_exception(write(Table::holding_registers, mm::holding_register_count, {1}), "Illegal data address");
  expect_exception(write(Table::holding_registers, mm::holding_clear_status, {5}), "Illegal data value");
  expect_exception(write(Table::holding_registers, 1, {10, 20, 30}), "Illegal data address");
  EXPECT_EQ(read_one(Table::holding_registers, 1), 30) << "a block that leaves the table writes nothing";
  // An output the e-stop holds off refuses to switch on.
  ASSERT_EQ(mockdev_->control("estop on"), "ok");
  expect_exception(write(Table::coils, mm::coil_heater, {1}), "Slave device or server failure");
}

INSTANTIATE_TEST_SUITE_P(Mockdev, Conformance, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& info) {
                           return info.param ? "Rtu" : "Tcp";
                         });

/// Hand-built Modbus TCP frames (no libmodbus on this side): what mbpoll cannot send.
class RawTcp : public ::testing::Test {
 protected:
  void SetUp() override
  {
    mockdev_ = std::make_unique<Mockdev>(dir_.path(), std::vector<std::string>{"--tcp", "127.0.0.1:0"});
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(mockdev_->port()));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    timeval timeout{2, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
  }
  void TearDown() override
  {
    if (fd_ >= 0) {
      ::close(fd_);
    }
  }

  /// Sends one PDU (function code and data) to unit 1; returns the reply's PDU.
  std::vector<std::uint8_t> transact(const std::vector<std::uint8_t>& pdu)
  {
    ++transaction_;
    const auto length = static_cast<std::uint16_t>(pdu.size() + 1);
    std::vector<std::uint8_t> adu{
        static_cast<std::uint8_t>(transaction_ >> 8U), static_cast<std::uint8_t>(transaction_ & 0xFFU), 0, 0,
        static_cast<std::uint8_t>(length >> 8U),       static_cast<std::uint8_t>(length & 0xFFU),       1};
    adu.insert(adu.end(), pdu.begin(), pdu.end());
    EXPECT_EQ(::send(fd_, adu.data(), adu.size(), 0), static_cast<ssize_t>(adu.size()));
    std::array<std::uint8_t, 260> reply{};
    std::size_t got = 0;
    while (got < 7 || got < 6 + static_cast<std::size_t>((reply[4] << 8U) | reply[5])) {
      const ssize_t n = ::recv(fd_, reply.data() + got, reply.size() - got, 0);
      if (n <= 0) {
        ADD_FAILURE() << "no reply";
        return {};
      }
      got += static_cast<std::size_t>(n);
    }
    EXPECT_EQ(reply[0], adu[0]);
    EXPECT_EQ(reply[1], adu[1]);
    return {reply.begin() + 7, reply.begin() + static_cast<std::ptrdiff_t>(got)};
  }

  static std::vector<std::uint8_t> request(std::uint8_t function, int address, int count)
  {
    return {function, static_cast<std::uint8_t>(address >> 8), static_cast<std::uint8_t>(address & 0xFF),
            static_cast<std::uint8_t>(count >> 8), static_cast<std::uint8_t>(count & 0xFF)};
  }

  TempDir dir_;
  std::unique_ptr<Mockdev> mockdev_;
  int fd_ = -1;
  std::uint16_t transaction_ = 0;
};

TEST_F(RawTcp, UnsupportedFunctionsAnswerException1)
{
  // Each request complete as its function defines it: 07 read exception status, 0x11 report server id,
  // 0x16 mask write register, 0x17 read/write multiple registers. The map has no use for them.
  const std::vector<std::vector<std::uint8_t>> requests{
      {0x07}, {0x11}, {0x16, 0, 0, 0xFF, 0xFF, 0, 0}, {0x17, 0, 0, 0, 1, 0, 0, 0, 1, 2, 0, 5}};
  for (const auto& pdu : requests) {
    const auto reply = transact(pdu);
    ASSERT_EQ(reply.size(), 2U) << "function " << int(pdu[0]);
    EXPECT_EQ(reply[0], pdu[0] | 0x80U);
    EXPECT_EQ(reply[1], 1) << "function " << int(pdu[0]);
  }
  // The connection still serves the map afterwards.
  const auto temp = transact(request(0x04, mm::register_sheet_temp, 1));
  ASSERT_EQ(temp.size(), 4U);
  EXPECT_EQ((temp[2] << 8U) | temp[3], 200);
}

TEST_F(RawTcp, QuantitiesOutsideTheFunctionsLimitsAnswerException3)
{
  for (std::uint8_t function : {0x01, 0x02}) {
    for (int count : {0, 2001}) {
      const auto reply = transact(request(function, 0, count));
      ASSERT_EQ(reply.size(), 2U);
      EXPECT_EQ(reply[0], function | 0x80U);
      EXPECT_EQ(reply[1], 3) << "function " << int(function) << " count " << count;
    }
  }
  for (std::uint8_t function : {0x03, 0x04}) {
    for (int count : {0, 126}) {
      const auto reply = transact(request(function, 0, count));
      ASSERT_EQ(reply.size(), 2U);
      EXPECT_EQ(reply[0], function | 0x80U);
      EXPECT_EQ(reply[1], 3) << "function " << int(function) << " count " << count;
    }
  }
  // A single coil written with a value other than 0xFF00 or 0x0000.
  const auto reply = transact({0x05, 0, 1, 0x12, 0x34});
  ASSERT_EQ(reply.size(), 2U);
  EXPECT_EQ(reply[1], 3);
  // Write multiple registers whose byte count does not match the quantity.
  const auto mismatch = transact({0x10, 0, 0, 0, 2, 2, 0, 1});
  ASSERT_EQ(mismatch.size(), 2U);
  EXPECT_EQ(mismatch[0], 0x90);
}

TEST_F(RawTcp, ReadsAnswerFromTheRequestedAddress)
{
  ASSERT_EQ(mockdev_->control("jump-clip 7.5"), "ok");
  const auto one = transact(request(0x04, mm::register_sheet_temp, 1));
  ASSERT_EQ(one.size(), 4U);
  EXPECT_EQ(one[1], 2);
  EXPECT_EQ((one[2] << 8U) | one[3], 200);
  const auto clip = transact(request(0x04, mm::register_clip_height, 2));
  ASSERT_EQ(clip.size(), 6U);
  EXPECT_EQ((clip[2] << 8U) | clip[3], 75);
}

}  // namespace
}  // namespace thermoform::drivers::testing
