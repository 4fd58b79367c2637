#pragma once
// thermoform-web's HTTP/1.1 and WebSocket server: the page, downloads of a job's outputs, uploads, and
// /ws, where each browser gets its own connection to thermoformd's socket (docs/web.md).

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "thermoform/web/uploads.hpp"

namespace boost::asio {
class io_context;
}

namespace thermoform::web {

class ServerCore;

struct WebOptions {
  std::filesystem::path socket;              ///< thermoformd's Unix socket
  std::string listen_host = "127.0.0.1";     ///< address literal to listen on
  unsigned short listen_port = 8080;         ///< 0 = any free port (tests)
  std::string token;                         ///< required on every request when not empty
  std::vector<std::string> allowed_origins;  ///< accepted besides the page's own origin
  std::filesystem::path page_dir;            ///< index.html, app.js, ...
  std::filesystem::path three_dir;           ///< Debian's three.js ("" or missing: no 3D view)
  std::filesystem::path upload_dir;          ///< inside the daemon's allowed_roots; "" = no uploads
  std::size_t max_upload_bytes = std::size_t{64} << 20;       ///< per upload
  std::size_t max_client_queue_bytes = std::size_t{4} << 20;  ///< per browser, then it is dropped
  std::size_t max_clients = 256;                              ///< WebSocket clients at once
  UploadRetention upload_retention;                           ///< when upload folders are removed
  std::chrono::milliseconds upload_sweep_period = std::chrono::minutes(10);  ///< how often that is checked
};

/// Checks the options: a non-loopback listen address needs a token; upload_dir, when set, must be an
/// absolute path. Throws std::runtime_error with one line naming the option.
void validate_options(const WebOptions& options);

class WebServer {
 public:
  /// The server runs on io's thread(s); nothing happens until start().
  WebServer(boost::asio::io_context& io, WebOptions options);
  ~WebServer();
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;

  /// Validates the options, builds the page's file table and listens. Throws std::runtime_error naming
  /// the address or directory.
  void start();
  /// The port listened on (after start()).
  [[nodiscard]] unsigned short port() const;
  /// Stops listening and closes every client. Call on the io thread.
  void stop();
  /// WebSocket clients connected now (read on the io thread).
  [[nodiscard]] std::size_t clients() const;

 private:
  std::shared_ptr<ServerCore> impl_;
};

}  // namespace thermoform::web
