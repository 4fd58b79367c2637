#include "thermoform/drivers/serial.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <libserialport.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <filesystem>

#include "device.hpp"

namespace thermoform::drivers {

namespace {

std::string sp_problem(const char* what)
{
  char* msg = sp_last_error_message();
  std::string s = fmt::format("{}: {}", what, msg != nullptr ? msg : "unknown error");
  sp_free_error_message(msg);
  return s;
}

}  // namespace

Result<std::vector<SerialPortInfo>> list_serial_ports()
{
  sp_port** list = nullptr;
  if (sp_list_ports(&list) != SP_OK) {
    return Error::make("serial ports", "", ErrorCode::io_error, sp_problem("list"));
  }
  std::vector<SerialPortInfo> ports;
  for (sp_port** p = list; *p != nullptr; ++p) {
    SerialPortInfo info;
    info.path = sp_get_port_name(*p);
    const char* desc = sp_get_port_description(*p);
    info.description = desc != nullptr ? desc : "";
    switch (sp_get_port_transport(*p)) {
      case SP_TRANSPORT_USB: {
        info.transport = "usb";
        int vid = 0, pid = 0;
        if (sp_get_port_usb_vid_pid(*p, &vid, &pid) == SP_OK) {
          info.usb_vid = vid;
          info.usb_pid = pid;
        }
        break;
      }
      case SP_TRANSPORT_BLUETOOTH:
        info.transport = "bluetooth";
        break;
      case SP_TRANSPORT_NATIVE:
        info.transport = "native";
        break;
    }
    ports.push_back(std::move(info));
  }
  sp_free_port_list(list);
  return ports;
}

std::string clip_line_checksum(std::string_view body)
{
  unsigned sum = 0;
  for (char c : body) {
    sum ^= static_cast<unsigned char>(c);
  }
  return fmt::format("{:02X}", sum);
}

std::optional<double> parse_clip_line(std::string_view line, std::string* problem)
{
  auto fail = [&](std::string why) -> std::optional<double> {
    if (problem != nullptr) {
      *problem = std::move(why);
    }
    return std::nullopt;
  };
  while (!line.empty() && (line.back() == '\r' || line.back() == '\n')) {
    line.remove_suffix(1);
  }
  std::string_view body = line;
  if (auto star = line.find('*'); star != std::string_view::npos) {
    body = line.substr(0, star);
    std::string_view given = line.substr(star + 1);
    std::string expected = clip_line_checksum(body);
    if (given.size() != 2 ||
        !(std::toupper(given[0]) == expected[0] && std::toupper(given[1]) == expected[1])) {
      return fail(fmt::format("checksum {} expected {}", given, expected));
    }
  }
  if (body.size() < 3 || body[0] != 'H' || body[1] != ' ') {
    return fail(fmt::format("\"{}\" is not \"H <mm>\"", line));
  }
  std::string number(body.substr(2));
  char* end = nullptr;
  errno = 0;
  double mm = std::strtod(number.c_str(), &end);
  if (end == number.c_str() || *end != '\0' || errno != 0 || !(mm > -1000.0 && mm < 10000.0)) {
    return fail(fmt::format("\"{}\" is not a height in mm", number));
  }
  return mm;
}

SerialClipSensor::SerialClipSensor(const DeviceSpec& spec, const base::Clock& clock)
    : spec_(spec), clock_(clock), backoff_(spec.reconnect_min)
{
  next_attempt_ = clock_.now();
}

SerialClipSensor::~SerialClipSensor()
{
  close_port();
}

std::string SerialClipSensor::describe() const
{
  return "serial clip sensor " + spec_.serial_port;
}

void SerialClipSensor::close_port()
{
  if (pty_fd_ >= 0) {
    ::close(pty_fd_);
    pty_fd_ = -1;
  }
  if (port_ != nullptr) {
    sp_close(port_);
    sp_free_port(port_);
    port_ = nullptr;
  }
}

Status SerialClipSensor::poll()
{
  auto now = clock_.now();
  if (port_ == nullptr && pty_fd_ < 0) {
    if (now < next_attempt_) {
      return Error::make(describe(), "", ErrorCode::disconnected, "not open (waiting to retry)");
    }
    auto fail_open = [&](const char* what) -> Status {
      std::string problem = sp_problem(what);
      close_port();
      state_ = ConnectionState::reconnecting;
      next_attempt_ = now + backoff_;
      backoff_ = std::min(backoff_ * 2, spec_.reconnect_max);
      return Error::make(describe(), "", ErrorCode::disconnected, problem);
    };
    // libserialport looks ports up by their /dev name; resolve links such as /dev/serial/by-id/...
    std::error_code ec;
    auto real = std::filesystem::canonical(spec_.serial_port, ec);
    std::string name = ec ? spec_.serial_port : real.string();
    if (name.rfind("/dev/pts/", 0) == 0) {
      // libserialport 0.1.1 cannot open pseudo terminals (sigrokproject/libserialport PR #4, not
      // merged); socat pty pairs in tests and sensor bridges use plain termios instead.
      pty_fd_ = open(name.c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
      termios tio{};
      if (pty_fd_ < 0 || tcgetattr(pty_fd_, &tio) != 0) {
        std::string problem = fmt::format("open: {}", std::strerror(errno));
        close_port();
        state_ = ConnectionState::reconnecting;
        next_attempt_ = now + backoff_;
        backoff_ = std::min(backoff_ * 2, spec_.reconnect_max);
        return Error::make(describe(), "", ErrorCode::disconnected, problem);
      }
      cfmakeraw(&tio);
      tcsetattr(pty_fd_, TCSANOW, &tio);
    } else if (sp_get_port_by_name(name.c_str(), &port_) != SP_OK) {
      return fail_open("find port");
    }
    if (port_ != nullptr && sp_open(port_, SP_MODE_READ) != SP_OK) {
      return fail_open("open");
    }
    if (port_ != nullptr &&
        (sp_set_baudrate(port_, spec_.baud) != SP_OK || sp_set_bits(port_, 8) != SP_OK ||
         sp_set_parity(port_, SP_PARITY_NONE) != SP_OK || sp_set_stopbits(port_, 1) != SP_OK)) {
      return fail_open("configure");
    }
    state_ = ConnectionState::connected;
    backoff_ = spec_.reconnect_min;
    partial_.clear();
  }
  char buf[256];
  while (true) {
    int n = 0;
    if (port_ != nullptr) {
      n = sp_nonblocking_read(port_, buf, sizeof(buf));
    } else {
      auto got = read(pty_fd_, buf, sizeof(buf));
      n = got >= 0 ? static_cast<int>(got) : (errno == EAGAIN || errno == EWOULDBLOCK ? 0 : -1);
    }
    if (n < 0) {
      std::string problem =
          port_ != nullptr ? sp_problem("read") : fmt::format("read: {}", std::strerror(errno));
      close_port();
      state_ = ConnectionState::reconnecting;
      next_attempt_ = now + backoff_;
      return Error::make(describe(), "", ErrorCode::io_error, problem);
    }
    if (n == 0) {
      break;
    }
    partial_.append(buf, static_cast<std::size_t>(n));
  }
  std::size_t nl = 0;
  while ((nl = partial_.find('\n')) != std::string::npos) {
    std::string line = partial_.substr(0, nl);
    partial_.erase(0, nl + 1);
    std::string problem;
    if (auto mm = parse_clip_line(line, &problem)) {
      latest_mm_ = *mm;
      latest_at_ = now;
    } else if (!line.empty() && line != "\r") {
      ++bad_lines_;
      last_problem_ = problem;
    }
  }
  if (partial_.size() > 4096) {  // a sensor that never sends a newline
    partial_.clear();
    ++bad_lines_;
    last_problem_ = "line longer than 4096 bytes";
  }
  return {};
}

Result<double> SerialClipSensor::clip_height_mm() const
{
  auto now = clock_.now();
  if (!latest_mm_ || now - latest_at_ > spec_.stale_after) {
    std::string why =
        latest_mm_
            ? fmt::format("no valid reading for {} ms",
                          std::chrono::duration_cast<std::chrono::milliseconds>(now - latest_at_).count())
            : std::string("no valid reading yet");
    if (!last_problem_.empty()) {
      why += fmt::format(" (last bad line: {})", last_problem_);
    }
    return Error::make(describe(), "clip_height_mm", ErrorCode::stale, why);
  }
  return *latest_mm_;
}

namespace detail {

namespace {

class SerialClipDevice final : public Device {
 public:
  SerialClipDevice(const DeviceSpec& spec, const base::Clock& clock) : sensor_(spec, clock) {}
  [[nodiscard]] std::string describe() const override { return sensor_.describe(); }
  void bind(const SignalBinding& /*binding*/) override {}
  Status refresh() override { return sensor_.poll(); }
  [[nodiscard]] Result<std::optional<double>> value(const SignalBinding& /*binding*/) const override
  {
    auto mm = sensor_.clip_height_mm();
    if (!mm) {
      return mm.error();
    }
    return std::optional<double>(*mm);
  }
  Status write(const SignalBinding& binding, bool /*on*/) override
  {
    return Error::make(describe(), address_label(binding), ErrorCode::unsupported, "a sensor has no outputs");
  }
  [[nodiscard]] ConnectionState connection() const override { return sensor_.connection(); }

 private:
  SerialClipSensor sensor_;
};

}  // namespace

std::unique_ptr<Device> make_serial_clip_device(const DeviceSpec& spec, const base::Clock& clock)
{
  return std::make_unique<SerialClipDevice>(spec, clock);
}

}  // namespace detail

}  // namespace thermoform::drivers
