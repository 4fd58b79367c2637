#pragma once
// The JSON-RPC server on a Unix stream socket: framing, per-client bounded output queues.

#include <array>
#include <asio/io_context.hpp>
#include <asio/local/stream_protocol.hpp>
#include <cstddef>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include "thermoform/protocol/framing.hpp"
#include "thermoform/protocol/jsonrpc.hpp"

namespace thermoform::daemon_core {

class ClientSession;

/// The reply to one request, sent later from the event loop (a command the machine thread answers).
/// Copyable; the first result() or error() sends, later calls do nothing. A client that has gone
/// meanwhile gets nothing, and a notification (no id) never gets a reply.
class DeferredReply {
 public:
  DeferredReply() = default;
  void result(const protocol::Json& value) const;
  void error(const protocol::RpcError& error) const;

 private:
  friend class ClientSession;
  DeferredReply(std::weak_ptr<ClientSession> session, std::optional<protocol::Json> id);
  std::weak_ptr<ClientSession> session_;
  std::optional<protocol::Json> id_;
  std::shared_ptr<bool> sent_;
};

/// One connected client. Lives as long as its socket is open.
class ClientSession : public std::enable_shared_from_this<ClientSession> {
 public:
  using Handler = std::function<protocol::Json(ClientSession&, const protocol::Request&)>;

  ClientSession(asio::local::stream_protocol::socket socket, Handler& handler, std::size_t max_queue_bytes,
                std::function<void(ClientSession&)> on_close);
  void start();
  /// Queues one serialised line. When the queue would exceed its cap the client is not reading:
  /// it is disconnected so it cannot hold memory or stall anyone else.
  void send(std::string line);
  /// Closes the connection (idempotent).
  void close();
  /// Inside a handler: the request being answered gets its reply through the returned object, not
  /// from the handler's return value. Event loop only.
  [[nodiscard]] DeferredReply defer();
  /// Queues the error reply for `id` (null when unknown), as a handler's RpcError would be.
  void send_error(const std::optional<protocol::Json>& id, const protocol::RpcError& error);

  /// Notification topics this client subscribed to ("job", "machine", "prompt"); empty = none.
  std::set<std::string> topics;
  /// Only notifications about this job, when set.
  std::optional<std::string> job_filter;
  [[nodiscard]] std::size_t queued_bytes() const noexcept { return queued_bytes_; }
  [[nodiscard]] bool closed() const noexcept { return closed_; }

 private:
  void read_more();
  void write_more();
  void handle_line(std::string_view line);

  asio::local::stream_protocol::socket socket_;
  Handler& handler_;
  std::size_t max_queue_bytes_;
  std::function<void(ClientSession&)> on_close_;
  protocol::LineSplitter splitter_;
  std::array<char, 65536> read_buffer_{};
  std::deque<std::string> queue_;
  std::size_t queued_bytes_ = 0;
  bool writing_ = false;
  bool closed_ = false;
  std::optional<protocol::Json> current_id_;  ///< the request being handled
  bool deferred_ = false;                     ///< its handler called defer()
};

struct SocketOptions {
  std::filesystem::path path = "/run/thermoform/thermoformd.sock";
  unsigned mode = 0660;
  std::string group;  ///< "" keeps the daemon's group
  std::size_t max_queue_bytes = std::size_t{4} << 20;
};

class RpcServer {
 public:
  /// `handler` answers a request (returns the result or throws protocol::RpcError).
  RpcServer(asio::io_context& io, SocketOptions options, ClientSession::Handler handler);
  ~RpcServer();
  /// Binds and listens. A stale socket file is replaced; a live one (another daemon) is an error.
  /// Throws std::runtime_error naming the path.
  void listen();
  /// Stops accepting and closes every client.
  void stop();
  /// Sends a notification to every client subscribed to `topic` (and to `job_id`, if it filters).
  void notify(const std::string& topic, const std::string& method, const protocol::Json& params,
              const std::string& job_id = "");
  [[nodiscard]] std::size_t client_count() const noexcept { return sessions_.size(); }
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return options_.path; }

 private:
  void accept_more();

  asio::io_context& io_;
  SocketOptions options_;
  ClientSession::Handler handler_;
  std::optional<asio::local::stream_protocol::acceptor> acceptor_;
  std::set<std::shared_ptr<ClientSession>> sessions_;
};

}  // namespace thermoform::daemon_core
