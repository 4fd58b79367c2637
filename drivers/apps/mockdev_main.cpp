// thermoform-mockdev: a simulated vacuum former that is a real Modbus server (TCP) or RTU slave,
// serving the default register map (docs/modbus.md) from the same SimulatedFormer as the in-process
// mock backend. Fault injection and operator prompts come from the command line and a Unix control
// socket; --record writes every event as JSON lines. See docs/drivers.md.
#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "thermoform/base/clock.hpp"
#include "thermoform/drivers/modbus_map.hpp"
#include "thermoform/drivers/simulated_former.hpp"
#include "thermoform/drivers/version.hpp"

namespace td = thermoform::drivers;
namespace tb = thermoform::base;
namespace mm = thermoform::drivers::modbus_map;

namespace {

volatile std::sig_atomic_t stop_requested = 0;

void on_signal(int /*sig*/)
{
  stop_requested = 1;
}

struct Options {
  std::string tcp;
  std::string rtu;
  int baud = 19200;
  std::string parity = "N";
  int unit_id = mm::default_unit_id;
  std::string operator_mode = "auto";
  td::OperatorBehaviour behaviour;
  td::FormerParams former;
  double time_scale = 1.0;
  std::string control_path;
  std::string record_path;
  std::vector<std::string> faults;  // control-language lines applied at start
  bool stop_answering = false;
  int delay_replies_ms = 0;
};

/// The connection-level faults (the former handles the rest).
struct LinkFaults {
  bool stop_answering = false;
  int delay_replies_ms = 0;
  bool drop_requested = false;
  std::chrono::steady_clock::time_point silent_until{};  // RTU "drop": no answers until then
};

class Recorder {
 public:
  Recorder(const std::string& path, const tb::Clock& real, const tb::ScaledClock& sim, double scale)
      : real_(real), sim_(sim), scale_(scale), start_(real.now())
  {
    if (!path.empty()) {
      out_.open(path, std::ios::trunc);
      if (!out_) {
        throw std::runtime_error(fmt::format("{}: cannot open for --record", path));
      }
    }
  }
  [[nodiscard]] bool enabled() const { return out_.is_open(); }
  /// Event times are on the scaled clock; the record gives both the real monotonic time (ms since the
  /// steady_clock epoch, comparable with other processes' steady_clock) and simulated seconds.
  void write(const td::FormerEvent& e)
  {
    if (!enabled()) {
      return;
    }
    auto sim_since_start = e.at - start_;
    auto real_at = start_ + std::chrono::duration_cast<tb::Duration>(sim_since_start / scale_);
    line(real_at, tb::to_seconds(sim_since_start), e.kind, e.name, e.value, e.detail);
  }
  void connection(const std::string& what, const std::string& detail)
  {
    if (enabled()) {
      line(real_.now(), tb::to_seconds(sim_.now() - start_), "connection", what, 0, detail);
    }
  }

 private:
  void line(tb::TimePoint real_at, double sim_s, const std::string& kind, const std::string& name,
            double value, const std::string& detail)
  {
    double t_ms = std::chrono::duration<double, std::milli>(real_at.time_since_epoch()).count();
    out_ << fmt::format(
                R"({{"t_ms":{:.3f},"sim_s":{:.3f},"kind":"{}","name":"{}","value":{},"detail":"{}"}})", t_ms,
                sim_s, kind, name, value, detail)
         << '\n'
         << std::flush;
  }
  const tb::Clock& real_;
  const tb::ScaledClock& sim_;
  double scale_;
  tb::TimePoint start_;
  std::ofstream out_;
};

int read_u16(const std::uint8_t* p)
{
  return (p[0] << 8) | p[1];
}

/// The Modbus exception for a request's quantity and address range, before anything is read or
/// written (Modbus Application Protocol 1.1b3, 6.1-6.12): 3 for a quantity outside the function's
/// limits, 2 for a range that leaves the table. 0 when the request may be served.
int check_range(int address, int count, int max_count, int table_size)
{
  if (count < 1 || count > max_count) {
    return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
  }
  if (address + count > table_size) {
    return MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS;
  }
  return 0;
}

/// Answers one Modbus indication from the former's state at this moment. The former fills the part
/// of the libmodbus mapping the request names (tab + address), which modbus_reply then sends; every
/// read therefore answers the state at the request, for any start address and count.
void serve(modbus_t* ctx, modbus_mapping_t* map, td::SimulatedFormer& former, const std::uint8_t* query,
           int length)
{
  int offset = modbus_get_header_length(ctx);
  int function = query[offset];
  int address = read_u16(query + offset + 1);
  int count = read_u16(query + offset + 3);
  int rc = 0;
  switch (function) {
    case MODBUS_FC_READ_COILS:
      rc = check_range(address, count, MODBUS_MAX_READ_BITS, mm::coil_count);
      if (rc == 0) {
        rc = former.read_coils(address, count, map->tab_bits + address);
      }
      break;
    case MODBUS_FC_READ_DISCRETE_INPUTS:
      rc = check_range(address, count, MODBUS_MAX_READ_BITS, mm::discrete_input_count);
      if (rc == 0) {
        rc = former.read_discrete_inputs(address, count, map->tab_input_bits + address);
      }
      break;
    case MODBUS_FC_READ_HOLDING_REGISTERS:
      rc = check_range(address, count, MODBUS_MAX_READ_REGISTERS, mm::holding_register_count);
      if (rc == 0) {
        rc = former.read_holding_registers(address, count, map->tab_registers + address);
      }
      break;
    case MODBUS_FC_READ_INPUT_REGISTERS:
      rc = check_range(address, count, MODBUS_MAX_READ_REGISTERS, mm::input_register_count);
      if (rc == 0) {
        rc = former.read_input_registers(address, count, map->tab_input_registers + address);
      }
      break;
    case MODBUS_FC_WRITE_SINGLE_COIL:
      if (count != 0xFF00 && count != 0) {
        rc = MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
      } else {
        rc = former.write_coil(address, count == 0xFF00);
      }
      break;
    case MODBUS_FC_WRITE_SINGLE_REGISTER:
      rc = former.write_register(address, static_cast<std::uint16_t>(count));
      break;
    case MODBUS_FC_WRITE_MULTIPLE_COILS:
      // All or nothing: the range is checked before the first coil is written.
      rc = check_range(address, count, MODBUS_MAX_WRITE_BITS, mm::coil_count);
      if (rc == 0 && query[offset + 5] != (count + 7) / 8) {
        rc = MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
      }
      for (int i = 0; i < count && rc == 0; ++i) {
        bool on = ((query[offset + 6 + i / 8] >> (i % 8)) & 1) != 0;
        rc = former.write_coil(address + i, on);
      }
      break;
    case MODBUS_FC_WRITE_MULTIPLE_REGISTERS:
      rc = check_range(address, count, MODBUS_MAX_WRITE_REGISTERS, mm::holding_register_count);
      if (rc == 0 && query[offset + 5] != 2 * count) {
        rc = MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
      }
      for (int i = 0; i < count && rc == 0; ++i) {
        rc = former.write_register(address + i,
                                   static_cast<std::uint16_t>(read_u16(query + offset + 6 + 2 * i)));
      }
      break;
    default:
      rc = MODBUS_EXCEPTION_ILLEGAL_FUNCTION;
  }
  if (rc != 0) {
    modbus_reply_exception(ctx, query, static_cast<unsigned>(rc));
    return;
  }
  // For writes modbus_reply only echoes (its copy of the write is overwritten by the next read).
  modbus_reply(ctx, query, length, map);
}

int make_control_socket(const std::string& path)
{
  int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof(addr.sun_path)) {
    throw std::runtime_error(fmt::format("--control {}: path too long for a Unix socket", path));
  }
  std::strncpy(addr.sun_path, path.c_str(), sizeof(addr.sun_path) - 1);
  unlink(path.c_str());
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 || listen(fd, 4) != 0) {
    throw std::runtime_error(fmt::format("--control {}: {}", path, std::strerror(errno)));
  }
  return fd;
}

std::string link_command(const std::string& line, LinkFaults& link)
{
  std::string cmd = line.substr(0, line.find(' '));
  std::string arg = line.find(' ') == std::string::npos ? "" : line.substr(line.find(' ') + 1);
  if (cmd == "drop-connection") {
    link.drop_requested = true;
    return "ok";
  }
  if (cmd == "stop-answering") {
    if (arg != "" && arg != "on" && arg != "off") {
      return "error: stop-answering: expected on or off";
    }
    link.stop_answering = arg != "off";
    return "ok";
  }
  if (cmd == "delay-replies") {
    try {
      link.delay_replies_ms = std::max(0, std::stoi(arg));
      return "ok";
    } catch (const std::exception&) {
      return fmt::format("error: delay-replies: \"{}\" is not a number of ms", arg);
    }
  }
  return fmt::format("error: unknown command \"{}\"", cmd);
}

std::string handle_command(const std::string& line, td::SimulatedFormer& former, LinkFaults& link)
{
  if (line.empty()) {
    return "error: empty command";
  }
  if (auto reply = td::apply_former_command(former, line)) {
    return *reply;
  }
  return link_command(line, link);
}

int run(const Options& opt)
{
  tb::SteadyClock real;
  tb::ScaledClock sim(real, opt.time_scale);
  td::OperatorBehaviour behaviour = opt.behaviour;
  behaviour.mode = opt.operator_mode == "auto" ? td::OperatorBehaviour::Mode::automatic
                                               : td::OperatorBehaviour::Mode::prompted;
  td::SimulatedFormer former(sim, opt.former, behaviour);
  Recorder recorder(opt.record_path, real, sim, opt.time_scale);
  former.set_event_sink([&](const td::FormerEvent& e) { recorder.write(e); });
  LinkFaults link;
  link.stop_answering = opt.stop_answering;
  link.delay_replies_ms = opt.delay_replies_ms;
  for (const auto& f : opt.faults) {
    std::string reply = handle_command(f, former, link);
    if (reply.rfind("error", 0) == 0) {
      fmt::print(stderr, "thermoform-mockdev: {}\n", reply);
      return 2;
    }
  }

  bool tcp = !opt.tcp.empty();
  modbus_t* ctx = nullptr;
  int listen_fd = -1;
  std::string description;
  if (tcp) {
    auto colon = opt.tcp.rfind(':');
    if (colon == std::string::npos) {
      fmt::print(stderr, "thermoform-mockdev: --tcp {}: expected HOST:PORT\n", opt.tcp);
      return 2;
    }
    std::string host = opt.tcp.substr(0, colon);
    int port = 0;
    try {
      port = std::stoi(opt.tcp.substr(colon + 1));
    } catch (const std::exception&) {
      port = -1;
    }
    if (port < 0 || port > 65535) {
      fmt::print(stderr, "thermoform-mockdev: --tcp {}: bad port\n", opt.tcp);
      return 2;
    }
    ctx = modbus_new_tcp(host.c_str(), port);
    if (ctx == nullptr || (listen_fd = modbus_tcp_listen(ctx, 4)) < 0) {
      fmt::print(stderr, "thermoform-mockdev: --tcp {}: cannot listen: {}\n", opt.tcp,
                 modbus_strerror(errno));
      return 1;
    }
    sockaddr_in bound{};
    socklen_t len = sizeof(bound);
    getsockname(listen_fd, reinterpret_cast<sockaddr*>(&bound), &len);
    description = fmt::format("modbus tcp {}:{} unit {}", host, ntohs(bound.sin_port), opt.unit_id);
  } else {
    ctx = modbus_new_rtu(opt.rtu.c_str(), opt.baud, opt.parity[0], 8, 1);
    if (ctx == nullptr || modbus_set_slave(ctx, opt.unit_id) != 0 || modbus_connect(ctx) != 0) {
      fmt::print(stderr, "thermoform-mockdev: --rtu {}: cannot open: {}\n", opt.rtu, modbus_strerror(errno));
      return 1;
    }
    description = fmt::format("modbus rtu {} unit {}", opt.rtu, opt.unit_id);
  }
  if (tcp) {
    modbus_set_slave(ctx, opt.unit_id);
  }
  modbus_mapping_t* map = modbus_mapping_new(mm::coil_count, mm::discrete_input_count,
                                             mm::holding_register_count, mm::input_register_count);
  int control_fd = opt.control_path.empty() ? -1 : make_control_socket(opt.control_path);

  fmt::print("thermoform-mockdev: listening on {}\n", description);
  if (control_fd >= 0) {
    fmt::print("thermoform-mockdev: control socket {}\n", opt.control_path);
  }
  std::fflush(stdout);

  std::vector<int> clients;                    // TCP client sockets
  std::map<int, std::string> control_clients;  // control connections and their partial lines
  std::vector<std::uint8_t> query(MODBUS_MAX_ADU_LENGTH);
  int rtu_fd = tcp ? -1 : modbus_get_socket(ctx);

  while (stop_requested == 0) {
    if (link.drop_requested) {
      link.drop_requested = false;
      if (tcp) {
        for (int c : clients) {
          close(c);
        }
        clients.clear();
      } else {
        link.silent_until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
      }
      recorder.connection("dropped", "injected");
    }
    std::vector<pollfd> fds;
    if (listen_fd >= 0) {
      fds.push_back({listen_fd, POLLIN, 0});
    }
    if (rtu_fd >= 0) {
      fds.push_back({rtu_fd, POLLIN, 0});
    }
    if (control_fd >= 0) {
      fds.push_back({control_fd, POLLIN, 0});
    }
    for (int c : clients) {
      fds.push_back({c, POLLIN, 0});
    }
    for (const auto& [c, partial] : control_clients) {
      fds.push_back({c, POLLIN, 0});
    }
    int n = poll(fds.data(), fds.size(), 2);
    former.tick();  // cut-offs happen on time even when nobody asks
    if (n <= 0) {
      continue;
    }
    for (const auto& p : fds) {
      if ((p.revents & (POLLIN | POLLHUP | POLLERR)) == 0) {
        continue;
      }
      if (p.fd == listen_fd) {
        int c = accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
        if (c >= 0) {
          int one = 1;
          setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
          clients.push_back(c);
          recorder.connection("accepted", "");
        }
      } else if (p.fd == control_fd) {
        int c = accept4(control_fd, nullptr, nullptr, SOCK_CLOEXEC);
        if (c >= 0) {
          control_clients[c] = "";
        }
      } else if (control_clients.count(p.fd) != 0) {
        char buf[512];
        ssize_t got = read(p.fd, buf, sizeof(buf));
        if (got <= 0) {
          close(p.fd);
          control_clients.erase(p.fd);
          continue;
        }
        std::string& partial = control_clients[p.fd];
        partial.append(buf, static_cast<std::size_t>(got));
        std::size_t nl = 0;
        while ((nl = partial.find('\n')) != std::string::npos) {
          std::string line = partial.substr(0, nl);
          partial.erase(0, nl + 1);
          if (!line.empty() && line.back() == '\r') {
            line.pop_back();
          }
          std::string reply = handle_command(line, former, link) + "\n";
          recorder.connection("control", line);
          (void)!write(p.fd, reply.data(), reply.size());
        }
      } else {
        modbus_set_socket(ctx, p.fd);
        int len = modbus_receive(ctx, query.data());
        if (len < 0) {
          if (tcp) {
            close(p.fd);
            clients.erase(std::remove(clients.begin(), clients.end(), p.fd), clients.end());
            recorder.connection("closed", "by client");
          } else {
            modbus_flush(ctx);
          }
          continue;
        }
        if (len == 0 || link.stop_answering || std::chrono::steady_clock::now() < link.silent_until) {
          continue;
        }
        if (link.delay_replies_ms > 0) {
          std::this_thread::sleep_for(std::chrono::milliseconds(link.delay_replies_ms));
        }
        serve(ctx, map, former, query.data(), len);
      }
    }
  }
  for (int c : clients) {
    close(c);
  }
  for (const auto& [c, partial] : control_clients) {
    close(c);
  }
  if (control_fd >= 0) {
    close(control_fd);
    unlink(opt.control_path.c_str());
  }
  if (listen_fd >= 0) {
    close(listen_fd);
  }
  modbus_mapping_free(map);
  modbus_close(ctx);
  modbus_free(ctx);
  fmt::print("thermoform-mockdev: stopped\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv)
{
  CLI::App app{"thermoform-mockdev: mock vacuum former over Modbus TCP/RTU (docs/drivers.md)"};
  app.set_version_flag("--version", fmt::format("thermoform-mockdev {}", td::version()));
  Options opt;
  auto* tcp = app.add_option("--tcp", opt.tcp, "serve Modbus TCP on HOST:PORT (port 0 = any free port)");
  auto* rtu = app.add_option("--rtu", opt.rtu, "serve Modbus RTU on a serial device or pty");
  tcp->excludes(rtu);
  app.add_option("--baud", opt.baud, "RTU baud rate")->capture_default_str();
  app.add_option("--parity", opt.parity, "RTU parity N|E|O")
      ->check(CLI::IsMember({"N", "E", "O"}))
      ->capture_default_str();
  app.add_option("--unit", opt.unit_id, "Modbus unit id")->check(CLI::Range(1, 247))->capture_default_str();
  app.add_option("--operator", opt.operator_mode, "auto: reacts to machine state; none: only to prompts")
      ->check(CLI::IsMember({"auto", "none"}))
      ->capture_default_str();
  app.add_option("--reaction-seconds", opt.behaviour.reaction_seconds, "operator reaction delay")
      ->capture_default_str();
  app.add_option("--load-seconds", opt.behaviour.load_seconds, "time to load the container")
      ->capture_default_str();
  app.add_option("--remove-seconds", opt.behaviour.remove_seconds, "time to remove it")
      ->capture_default_str();
  app.add_option("--clip-speed", opt.behaviour.clip_speed_mm_per_s, "crank speed, mm/s")
      ->capture_default_str();
  app.add_option("--slowness", opt.behaviour.slowness, "misbehaviour: delays times this")
      ->capture_default_str();
  app.add_flag("--never-comes", opt.behaviour.never_comes, "misbehaviour: the operator ignores everything");
  app.add_option("--disturb-after", opt.behaviour.disturb_after_seconds,
                 "misbehaviour: lift the clip this many s into each heater pulse");
  app.add_flag("--container", opt.former.initial_container_present,
               "start with the container in the machine");
  bool no_sensor = false;
  app.add_flag("--no-sheet-sensor", no_sensor, "report 0x8000 (no sensor) for the sheet temperature");
  app.add_option("--time-scale", opt.time_scale, "run the simulated world N times faster")
      ->check(CLI::Range(0.001, 10000.0))
      ->capture_default_str();
  app.add_option("--control", opt.control_path, "Unix socket for run-time commands (docs/drivers.md)");
  app.add_option("--record", opt.record_path, "write every output change and input event as JSON lines");
  app.add_option("--fault", opt.faults,
                 "a control command applied at start, e.g. --fault 'estop on' (repeatable)");
  app.add_flag("--stop-answering", opt.stop_answering, "read requests but never answer");
  app.add_option("--delay-replies", opt.delay_replies_ms, "delay every reply by MS")
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);
  opt.former.has_sheet_temp_sensor = !no_sensor;
  if (opt.tcp.empty() && opt.rtu.empty()) {
    fmt::print(stderr, "thermoform-mockdev: one of --tcp HOST:PORT or --rtu DEVICE is required\n");
    return 2;
  }
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
  try {
    return run(opt);
  } catch (const std::exception& e) {
    fmt::print(stderr, "thermoform-mockdev: {}\n", e.what());
    return 1;
  }
}
