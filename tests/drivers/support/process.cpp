#include "process.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <regex>
#include <stdexcept>
#include <thread>

namespace thermoform::drivers::testing {

using namespace std::chrono_literals;

std::optional<std::string> find_program(const std::string& name)
{
  const char* path = std::getenv("PATH");
  std::string p = path != nullptr ? path : "/usr/bin:/bin";
  std::size_t start = 0;
  while (start <= p.size()) {
    auto end = p.find(':', start);
    std::string dir = p.substr(start, end == std::string::npos ? std::string::npos : end - start);
    auto candidate = std::filesystem::path(dir) / name;
    if (!dir.empty() && access(candidate.c_str(), X_OK) == 0) {
      return candidate.string();
    }
    if (end == std::string::npos) {
      break;
    }
    start = end + 1;
  }
  return std::nullopt;
}

TempDir::TempDir()
{
  std::string tmpl = "/tmp/thermoform-test-XXXXXX";
  if (mkdtemp(tmpl.data()) == nullptr) {
    throw std::runtime_error("mkdtemp failed");
  }
  path_ = tmpl;
}

TempDir::~TempDir()
{
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

Subprocess::Subprocess(const std::vector<std::string>& argv)
{
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) {
    throw std::runtime_error("pipe failed");
  }
  pid_t parent = getpid();
  pid_ = fork();
  if (pid_ < 0) {
    throw std::runtime_error("fork failed");
  }
  if (pid_ == 0) {
    // Child: die with the test binary, whatever happens to it.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) {
      _exit(127);
    }
    dup2(fds[1], STDOUT_FILENO);
    dup2(fds[1], STDERR_FILENO);
    std::vector<char*> args;
    args.reserve(argv.size() + 1);
    for (const auto& a : argv) {
      args.push_back(const_cast<char*>(a.c_str()));
    }
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  close(fds[1]);
  out_fd_ = fds[0];
}

Subprocess::~Subprocess()
{
  stop(500ms);
  if (out_fd_ >= 0) {
    close(out_fd_);
  }
}

bool Subprocess::read_some(std::chrono::milliseconds timeout)
{
  pollfd p{out_fd_, POLLIN, 0};
  if (poll(&p, 1, static_cast<int>(timeout.count())) <= 0) {
    return false;
  }
  char buf[4096];
  ssize_t n = read(out_fd_, buf, sizeof(buf));
  if (n <= 0) {
    return false;
  }
  output_.append(buf, static_cast<std::size_t>(n));
  return true;
}

std::optional<std::string> Subprocess::wait_for_line(const std::string& needle,
                                                     std::chrono::milliseconds timeout)
{
  auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    std::size_t nl = 0;
    while ((nl = output_.find('\n', scanned_)) != std::string::npos) {
      std::string line = output_.substr(scanned_, nl - scanned_);
      scanned_ = nl + 1;
      if (line.find(needle) != std::string::npos) {
        return line;
      }
    }
    auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0 || !read_some(left)) {
      if (std::chrono::steady_clock::now() >= deadline) {
        return std::nullopt;
      }
      if (wait_exit(0ms)) {
        return std::nullopt;
      }
    }
  }
}

std::optional<int> Subprocess::wait_exit(std::chrono::milliseconds timeout)
{
  auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!reaped_) {
    pid_t r = waitpid(pid_, &status_, WNOHANG);
    if (r == pid_) {
      reaped_ = true;
      break;
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      return std::nullopt;
    }
    std::this_thread::sleep_for(5ms);
  }
  while (read_some(0ms)) {
  }
  return WIFEXITED(status_) ? WEXITSTATUS(status_) : 128 + WTERMSIG(status_);
}

int Subprocess::stop(std::chrono::milliseconds grace)
{
  if (pid_ <= 0) {
    return -1;
  }
  if (!reaped_) {
    kill(pid_, SIGTERM);
    if (!wait_exit(grace)) {
      kill(pid_, SIGKILL);
      wait_exit(2000ms);
    }
  }
  return *wait_exit(0ms);
}

PtyPair::PtyPair(const std::filesystem::path& dir) : dir_(dir)
{
  auto socat = find_program("socat");
  if (!socat) {
    throw std::runtime_error("socat not installed");
  }
  socat_.emplace(std::vector<std::string>{*socat, "-d", "-d", "pty,raw,echo=0,link=" + a(),
                                          "pty,raw,echo=0,link=" + b()});
  auto deadline = std::chrono::steady_clock::now() + 5s;
  while (!(std::filesystem::exists(a()) && std::filesystem::exists(b()))) {
    if (std::chrono::steady_clock::now() > deadline) {
      throw std::runtime_error("socat did not create the pty links: " + socat_->output());
    }
    std::this_thread::sleep_for(10ms);
  }
}

std::string mockdev_path()
{
  return THERMOFORM_BINARY_DIR "/drivers/thermoform-mockdev";
}

Mockdev::Mockdev(const std::filesystem::path& dir, std::vector<std::string> args)
{
  control_ = (dir / "control.sock").string();
  std::vector<std::string> argv{mockdev_path()};
  argv.insert(argv.end(), args.begin(), args.end());
  argv.insert(argv.end(), {"--control", control_});
  process_.emplace(argv);
  auto line = process_->wait_for_line("listening on", 5s);
  if (!line) {
    throw std::runtime_error("mockdev did not start: " + process_->output());
  }
  std::smatch m;
  if (std::regex_search(*line, m, std::regex(R"(tcp .*:(\d+) unit)"))) {
    port_ = std::stoi(m[1]);
  }
  if (!process_->wait_for_line("control socket", 5s)) {
    throw std::runtime_error("mockdev has no control socket: " + process_->output());
  }
}

std::string Mockdev::control(const std::string& command)
{
  int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, control_.c_str(), sizeof(addr.sun_path) - 1);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    close(fd);
    return "error: cannot connect to the control socket";
  }
  std::string line = command + "\n";
  (void)!write(fd, line.data(), line.size());
  std::string reply;
  char c = 0;
  pollfd p{fd, POLLIN, 0};
  while (poll(&p, 1, 5000) > 0 && read(fd, &c, 1) == 1 && c != '\n') {
    reply.push_back(c);
  }
  close(fd);
  return reply;
}

}  // namespace thermoform::drivers::testing
