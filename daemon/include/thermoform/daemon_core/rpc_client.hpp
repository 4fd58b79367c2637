#pragma once
// A small blocking JSON-RPC client over the daemon's Unix socket (thermoformctl and tests).
// Header-only and free of Asio so the CLI needs nothing but the protocol library.

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>

#include "thermoform/protocol/framing.hpp"
#include "thermoform/protocol/jsonrpc.hpp"

namespace thermoform::daemon_core {

/// The daemon could not be reached or the connection broke; the message names the socket path.
class ConnectionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class RpcClient {
 public:
  /// Connects to the socket. Throws ConnectionError naming the path when it is missing or refuses.
  explicit RpcClient(const std::filesystem::path& socket_path) : path_(socket_path.string())
  {
    if (!std::filesystem::exists(std::filesystem::symlink_status(socket_path))) {
      throw ConnectionError(path_ + ": no such socket (is thermoformd running?)");
    }
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    if (path_.size() >= sizeof(address.sun_path)) {
      throw ConnectionError(path_ + ": socket path too long");
    }
    std::memcpy(address.sun_path, path_.c_str(), path_.size() + 1);
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0 || ::connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
      const std::string why = std::strerror(errno);
      close_fd();
      throw ConnectionError(path_ + ": cannot connect: " + why);
    }
  }
  ~RpcClient() { close_fd(); }
  RpcClient(const RpcClient&) = delete;
  RpcClient& operator=(const RpcClient&) = delete;

  /// Sends raw bytes (tests use this for malformed input). Throws ConnectionError.
  void send_raw(std::string_view bytes)
  {
    while (!bytes.empty()) {
      const ssize_t n = ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL);
      if (n < 0) {
        if (errno == EINTR) {
          continue;
        }
        throw ConnectionError(path_ + ": send: " + std::strerror(errno));
      }
      bytes.remove_prefix(static_cast<std::size_t>(n));
    }
  }

  /// The next line from the daemon, or nullopt on timeout. Throws ConnectionError on EOF.
  std::optional<std::string> read_line(std::chrono::milliseconds timeout)
  {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (lines_.empty()) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() < 0) {
        return std::nullopt;
      }
      pollfd p{fd_, POLLIN, 0};
      const int ready = ::poll(&p, 1, static_cast<int>(left.count()));
      if (ready < 0 && errno == EINTR) {
        continue;
      }
      if (ready <= 0) {
        return std::nullopt;
      }
      char buffer[65536];
      const ssize_t n = ::recv(fd_, buffer, sizeof(buffer), 0);
      if (n <= 0) {
        throw ConnectionError(path_ + ": the daemon closed the connection");
      }
      splitter_.feed(std::string_view(buffer, static_cast<std::size_t>(n)));
    }
    std::string line = std::move(lines_.front());
    lines_.pop_front();
    return line;
  }

  /// Calls `method` and waits for its response; notifications arriving meanwhile are kept for
  /// next_notification(). Returns the result; throws protocol::RpcError for an error response
  /// and ConnectionError on timeout or a broken connection.
  protocol::Json call(std::string_view method, const protocol::Json& params = protocol::Json::object(),
                      std::chrono::milliseconds timeout = std::chrono::seconds(10))
  {
    const std::int64_t id = ++next_id_;
    send_raw(protocol::make_request(id, method, params));
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      auto line = read_line(std::max(left, std::chrono::milliseconds(0)));
      if (!line) {
        throw ConnectionError(path_ + ": no answer to " + std::string(method));
      }
      auto incoming = protocol::parse_incoming(*line);
      if (incoming.notification) {
        notifications_.push_back(std::move(*incoming.notification));
        continue;
      }
      if (incoming.response->id != id) {
        continue;
      }
      if (incoming.response->error) {
        throw *incoming.response->error;
      }
      return *incoming.response->result;
    }
  }

  /// The next notification (queued or arriving within timeout), or nullopt.
  std::optional<protocol::Request> next_notification(std::chrono::milliseconds timeout)
  {
    if (!notifications_.empty()) {
      auto n = std::move(notifications_.front());
      notifications_.pop_front();
      return n;
    }
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      auto line = read_line(std::max(left, std::chrono::milliseconds(0)));
      if (!line) {
        return std::nullopt;
      }
      auto incoming = protocol::parse_incoming(*line);
      if (incoming.notification) {
        return incoming.notification;
      }
    }
  }

  [[nodiscard]] int fd() const noexcept { return fd_; }

 private:
  void close_fd()
  {
    if (fd_ >= 0) {
      ::close(fd_);
      fd_ = -1;
    }
  }

  std::string path_;
  int fd_ = -1;
  std::int64_t next_id_ = 0;
  std::deque<std::string> lines_;
  std::deque<protocol::Request> notifications_;
  protocol::LineSplitter splitter_{[this](std::string_view l) { lines_.emplace_back(l); },
                                   [this] { lines_.emplace_back("{\"oversized\":true}"); },
                                   std::size_t{64} << 20};
};

}  // namespace thermoform::daemon_core
