// The HTTP and WebSocket sessions of thermoform-web. One io_context thread; every browser on /ws has its
// own connection to thermoformd, so JSON-RPC ids, events.subscribe and deferred replies pass through
// unchanged and the daemon's per-client queue bounds that connection (docs/web.md says why and what it
// costs).
#include "thermoform/web/server.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <array>
#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/local/stream_protocol.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <fstream>
#include <set>
#include <sstream>

#include "thermoform/protocol/framing.hpp"
#include "thermoform/protocol/jsonrpc.hpp"
#include "thermoform/web/access.hpp"
#include "thermoform/web/files.hpp"
#include "thermoform/web/uploads.hpp"

namespace thermoform::web {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using local = net::local::stream_protocol;
using Json = nlohmann::json;
using Request = http::request<http::string_body>;
using Response = http::response<http::string_body>;

void validate_options(const WebOptions& options)
{
  if (options.socket.empty()) {
    throw std::runtime_error("--socket: the daemon's socket path is required");
  }
  if (!is_loopback(options.listen_host) && options.token.empty()) {
    throw std::runtime_error(
        fmt::format("--listen {}: a non-loopback address needs a token (--token-file, or --generate-token)",
                    options.listen_host));
  }
  if (!options.upload_dir.empty() && !options.upload_dir.is_absolute()) {
    throw std::runtime_error(
        fmt::format("--upload-dir {}: must be an absolute path", options.upload_dir.string()));
  }
}

namespace {

std::string notification_line(std::string_view method, const Json& params)
{
  auto line = protocol::make_notification(method, params);
  line.pop_back();  // WebSocket messages carry no newline
  return line;
}

std::string read_whole_file(const std::filesystem::path& file)
{
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string url_path(std::string_view target)
{
  return std::string(target.substr(0, target.find('?')));
}

}  // namespace

// ---------------------------------------------------------------------------------------------------
// One request/response with the daemon, for the server's own needs (job.get before a download).

class DaemonCall : public std::enable_shared_from_this<DaemonCall> {
 public:
  using Callback = std::function<void(std::optional<Json> result, std::string error)>;
  DaemonCall(net::io_context& io, std::filesystem::path socket, std::string method, Json params,
             Callback done)
      : socket_(io),
        timer_(io),
        path_(std::move(socket)),
        request_(protocol::make_request(1, method, params)),
        done_(std::move(done)),
        splitter_([this](std::string_view line) { on_line(line); }, [this] { finish({}, "reply too long"); },
                  std::size_t{16} << 20)
  {
  }

  void start()
  {
    timer_.expires_after(std::chrono::seconds(10));
    timer_.async_wait([self = shared_from_this()](const boost::system::error_code& ec) {
      if (!ec) {
        self->finish({}, "the daemon did not answer");
      }
    });
    socket_.async_connect(local::endpoint(path_.string()), [self = shared_from_this()](const auto& ec) {
      if (ec) {
        self->finish({}, "thermoformd is not reachable: " + ec.message());
        return;
      }
      net::async_write(self->socket_, net::buffer(self->request_), [self](const auto& wec, std::size_t) {
        if (wec) {
          self->finish({}, "thermoformd closed the connection");
          return;
        }
        self->read_more();
      });
    });
  }

 private:
  void read_more()
  {
    socket_.async_read_some(net::buffer(buffer_), [self = shared_from_this()](const auto& ec, std::size_t n) {
      if (ec) {
        self->finish({}, "thermoformd closed the connection");
        return;
      }
      self->splitter_.feed(std::string_view(self->buffer_.data(), n));
      if (self->done_) {
        self->read_more();
      }
    });
  }

  void on_line(std::string_view line)
  {
    try {
      auto incoming = protocol::parse_incoming(line);
      if (incoming.response && incoming.response->id == 1) {
        if (incoming.response->error) {
          finish({}, incoming.response->error->what());
        } else {
          finish(incoming.response->result, {});
        }
      }
    } catch (const std::exception& e) {
      finish({}, e.what());
    }
  }

  void finish(std::optional<Json> result, std::string error)
  {
    if (!done_) {
      return;
    }
    auto done = std::move(done_);
    done_ = nullptr;
    timer_.cancel();
    boost::system::error_code ignored;
    socket_.close(ignored);
    done(std::move(result), std::move(error));
  }

  local::socket socket_;
  net::steady_timer timer_;
  std::filesystem::path path_;
  std::string request_;
  Callback done_;
  std::array<char, 65536> buffer_{};
  protocol::LineSplitter splitter_;
};

// ---------------------------------------------------------------------------------------------------

class WsSession;

class ServerCore : public std::enable_shared_from_this<ServerCore> {
 public:
  ServerCore(net::io_context& io, WebOptions options) : io_(io), options_(std::move(options)), acceptor_(io)
  {
  }

  void start();
  void stop();
  void accept_more();
  void sweep_uploads();
  void arm_upload_sweep();

  net::io_context& io_;
  WebOptions options_;
  tcp::acceptor acceptor_;
  net::steady_timer sweep_timer_{io_};
  std::optional<StaticFiles> files_;
  std::set<std::shared_ptr<WsSession>> sessions_;
  std::uint64_t next_client_ = 0;
  bool stopped_ = false;
};

/// A browser on /ws and its own connection to thermoformd.
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(beast::tcp_stream&& stream, std::weak_ptr<ServerCore> server, std::uint64_t number)
      : ws_(std::move(stream)),
        daemon_(ws_.get_executor()),
        server_(std::move(server)),
        number_(number),
        splitter_([this](std::string_view line) { send_to_browser(std::string(line)); },
                  [this] {
                    send_to_browser(notification_line("web.error", {{"message", "daemon line too long"}}));
                  },
                  std::size_t{16} << 20)
  {
    if (auto s = server_.lock()) {
      max_queue_bytes_ = s->options_.max_client_queue_bytes;
      socket_path_ = s->options_.socket;
    }
  }

  void run(Request request)
  {
    beast::get_lowest_layer(ws_).expires_never();
    // Pings an idle browser and drops one that stops answering (no half-open sessions).
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(protocol::max_line_bytes);
    ws_.async_accept(request, [self = shared_from_this()](const beast::error_code& ec) {
      if (ec) {
        self->close();
        return;
      }
      self->connect_daemon();
      self->read_browser();
    });
  }

  void close()
  {
    if (closed_) {
      return;
    }
    closed_ = true;
    boost::system::error_code ignored;
    daemon_.close(ignored);
    beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ignored);
    beast::get_lowest_layer(ws_).close();
    if (auto s = server_.lock()) {
      s->sessions_.erase(shared_from_this());
    }
  }

 private:
  void connect_daemon()
  {
    daemon_.async_connect(local::endpoint(socket_path_.string()),
                          [self = shared_from_this()](const auto& ec) {
                            if (self->closed_) {
                              return;
                            }
                            if (ec) {
                              self->daemon_gone("thermoformd is not reachable: " + ec.message());
                              return;
                            }
                            self->daemon_connected_ = true;
                            self->send_to_browser(notification_line("web.daemon", {{"connected", true}}));
                            self->resume_daemon();
                            self->write_daemon();
                          });
  }

  /// Tells the browser and closes it cleanly once that is written; the page reconnects by itself.
  void daemon_gone(const std::string& why)
  {
    if (close_after_write_) {
      return;
    }
    daemon_connected_ = false;
    if (to_browser_bytes_ >= max_queue_bytes_ / 2) {
      // A browser that is not reading (the usual reason the daemon dropped us) gets no goodbye.
      spdlog::warn("browser {}: {} with {} bytes unsent: dropping it", number_, why, to_browser_bytes_);
      close();
      return;
    }
    send_to_browser(notification_line("web.daemon", {{"connected", false}, {"message", why}}));
    close_after_write_ = true;
    boost::system::error_code ignored;
    daemon_.close(ignored);
    write_browser();
  }

  void read_browser()
  {
    ws_.async_read(in_, [self = shared_from_this()](const beast::error_code& ec, std::size_t) {
      if (ec || self->closed_) {
        self->close();
        return;
      }
      auto text = beast::buffers_to_string(self->in_.data());
      self->in_.consume(self->in_.size());
      self->from_browser(std::move(text));
      self->read_browser();
    });
  }

  void from_browser(std::string text)
  {
    // The socket's framing is one message per line: a message with a line break is re-serialised.
    if (text.find_first_of("\r\n") != std::string::npos) {
      auto parsed = Json::parse(text, nullptr, false);
      if (parsed.is_discarded()) {
        auto error = protocol::make_error(nullptr, protocol::ErrorCode::parse_error, "invalid JSON");
        error.pop_back();
        send_to_browser(std::move(error));
        return;
      }
      text = parsed.dump();
    }
    text.push_back('\n');
    to_daemon_bytes_ += text.size();
    if (to_daemon_bytes_ > max_queue_bytes_) {
      spdlog::warn("browser {} sends faster than thermoformd reads: dropping it", number_);
      close();
      return;
    }
    to_daemon_.push_back(std::move(text));
    write_daemon();
  }

  void write_daemon()
  {
    if (!daemon_connected_ || daemon_writing_ || to_daemon_.empty() || closed_) {
      return;
    }
    daemon_writing_ = true;
    net::async_write(daemon_, net::buffer(to_daemon_.front()),
                     [self = shared_from_this()](const boost::system::error_code& ec, std::size_t) {
                       self->daemon_writing_ = false;
                       if (self->closed_) {
                         return;
                       }
                       if (ec) {
                         self->daemon_gone("thermoformd closed the connection");
                         return;
                       }
                       self->to_daemon_bytes_ -= self->to_daemon_.front().size();
                       self->to_daemon_.pop_front();
                       self->write_daemon();
                     });
  }

  void read_daemon()
  {
    daemon_.async_read_some(net::buffer(daemon_buffer_),
                            [self = shared_from_this()](const auto& ec, std::size_t n) {
                              if (self->closed_ || !self->daemon_connected_) {
                                return;
                              }
                              if (ec) {
                                self->daemon_gone("thermoformd closed the connection");
                                return;
                              }
                              self->splitter_.feed(std::string_view(self->daemon_buffer_.data(), n));
                              self->daemon_reading_ = false;
                              self->resume_daemon();
                            });
  }

  /// Reads on from the daemon. Never paused: a paused read would not see the daemon go away, and the
  /// daemon must never wait for a browser; the browser's queue bound (send_to_browser) drops it instead.
  void resume_daemon()
  {
    if (closed_ || !daemon_connected_ || daemon_reading_) {
      return;
    }
    daemon_reading_ = true;
    read_daemon();
  }

  void send_to_browser(std::string message)
  {
    if (closed_ || close_after_write_) {
      return;
    }
    if (to_browser_bytes_ + message.size() > max_queue_bytes_) {
      // The daemon keeps writing to us at its pace; a browser that cannot keep up loses only itself.
      spdlog::warn("browser {} does not read ({} bytes queued): dropping it", number_, to_browser_bytes_);
      close();
      return;
    }
    to_browser_bytes_ += message.size();
    to_browser_.push_back(std::move(message));
    write_browser();
  }

  void write_browser()
  {
    if (closed_ || browser_writing_) {
      return;
    }
    if (to_browser_.empty()) {
      if (close_after_write_) {
        browser_writing_ = true;
        ws_.async_close(websocket::close_code::try_again_later,
                        [self = shared_from_this()](const beast::error_code&) { self->close(); });
      }
      return;
    }
    browser_writing_ = true;
    ws_.text(true);
    ws_.async_write(net::buffer(to_browser_.front()),
                    [self = shared_from_this()](const beast::error_code& ec, std::size_t) {
                      self->browser_writing_ = false;
                      if (ec || self->closed_) {
                        self->close();
                        return;
                      }
                      self->to_browser_bytes_ -= self->to_browser_.front().size();
                      self->to_browser_.pop_front();
                      self->write_browser();
                    });
  }

  websocket::stream<beast::tcp_stream> ws_;
  local::socket daemon_;
  std::weak_ptr<ServerCore> server_;
  std::uint64_t number_;
  std::filesystem::path socket_path_;
  std::size_t max_queue_bytes_ = std::size_t{4} << 20;
  beast::flat_buffer in_;
  std::array<char, 65536> daemon_buffer_{};
  protocol::LineSplitter splitter_;
  std::deque<std::string> to_browser_;
  std::size_t to_browser_bytes_ = 0;
  std::deque<std::string> to_daemon_;
  std::size_t to_daemon_bytes_ = 0;
  bool browser_writing_ = false;
  bool daemon_writing_ = false;
  bool daemon_reading_ = false;
  bool daemon_connected_ = false;
  bool close_after_write_ = false;
  bool closed_ = false;
};

// ---------------------------------------------------------------------------------------------------

/// One HTTP connection: requests in order, each answered before the next is read.
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket socket, std::shared_ptr<ServerCore> server)
      : stream_(std::move(socket)), server_(std::move(server))
  {
  }

  void read()
  {
    parser_.emplace();
    parser_->header_limit(16 * 1024);
    parser_->body_limit(server_->options_.max_upload_bytes);
    stream_.expires_after(std::chrono::seconds(60));
    http::async_read(stream_, buffer_, *parser_,
                     [self = shared_from_this()](const beast::error_code& ec, std::size_t) {
                       if (ec == http::error::body_limit) {
                         Request head;
                         self->reply(self->plain(head, http::status::payload_too_large,
                                                 fmt::format("upload larger than {} bytes",
                                                             self->server_->options_.max_upload_bytes)),
                                     false);
                         return;
                       }
                       if (ec) {
                         self->shutdown();
                         return;
                       }
                       self->handle(self->parser_->release());
                     });
  }

 private:
  /// The table of routes: method, path (exact, or a prefix when it ends in '/'), handler.
  struct Route {
    http::verb verb;
    std::string_view path;
    void (HttpSession::*handler)(Request&);
  };

  void handle(Request request)
  {
    const auto& options = server_->options_;
    const std::string target(request.target());
    if (!options.token.empty()) {
      const auto token = presented_token(std::string_view(request[http::field::authorization]),
                                         std::string_view(request[http::field::cookie]), target);
      if (!token || !token_matches(options.token, *token)) {
        reply(plain(request, http::status::unauthorized,
                    "a valid token is required (?token=, cookie or Bearer)"));
        return;
      }
    }
    const bool upgrade = websocket::is_upgrade(request);
    const bool state_changing = request.method() != http::verb::get && request.method() != http::verb::head;
    if ((upgrade || state_changing) &&
        !origin_allowed(std::string_view(request[http::field::origin]),
                        std::string_view(request[http::field::host]), options.allowed_origins)) {
      reply(plain(request, http::status::forbidden, "Origin not allowed"));
      return;
    }
    const auto path = url_path(target);
    if (upgrade) {
      if (path != "/ws") {
        reply(plain(request, http::status::not_found, "WebSocket only at /ws"));
        return;
      }
      if (server_->sessions_.size() >= options.max_clients) {
        reply(plain(request, http::status::service_unavailable, "too many clients"));
        return;
      }
      auto session = std::make_shared<WsSession>(std::move(stream_), server_, ++server_->next_client_);
      server_->sessions_.insert(session);
      session->run(std::move(request));
      return;
    }
    static const std::array<Route, 4> routes = {
        Route{http::verb::get, "/api/jobs/", &HttpSession::on_download},
        Route{http::verb::post, "/api/upload", &HttpSession::on_upload},
        Route{http::verb::delete_, "/api/uploads/", &HttpSession::on_delete_upload},
        Route{http::verb::get, "/api/info", &HttpSession::on_info},
    };
    for (const auto& route : routes) {
      const bool match = route.path.ends_with('/') ? path.starts_with(route.path) : path == route.path;
      if (match && route.verb == request.method()) {
        (this->*route.handler)(request);
        return;
      }
    }
    if (request.method() == http::verb::get || request.method() == http::verb::head) {
      on_static(request, path);
      return;
    }
    reply(plain(request, http::status::method_not_allowed, "method not allowed"));
  }

  void on_static(Request& request, const std::string& path)
  {
    const auto* file = server_->files_->find(path);
    if (file == nullptr) {
      reply(plain(request, http::status::not_found, "not found"));
      return;
    }
    Response response{http::status::ok, request.version()};
    response.set(http::field::content_type, content_type(*file));
    response.set(http::field::cache_control, "no-cache");
    response.body() = read_whole_file(*file);
    // A page opened with ?token= keeps the token in a cookie, so the address bar can drop it.
    const auto& token = server_->options_.token;
    if (!token.empty() && query_value(request.target(), "token")) {
      response.set(http::field::set_cookie,
                   fmt::format("{}={}; Path=/; HttpOnly; SameSite=Strict", token_cookie, token));
    }
    finish(request, response);
  }

  void on_info(Request& request)
  {
    Json info{{"three", server_->files_->has_three()},
              {"uploads", !server_->options_.upload_dir.empty()},
              {"max_upload_bytes", server_->options_.max_upload_bytes}};
    Response response{http::status::ok, request.version()};
    response.set(http::field::content_type, "application/json");
    response.body() = info.dump();
    finish(request, response);
  }

  /// GET /api/jobs/ID/outputs/KEY: the file the daemon lists as that job's output KEY.
  void on_download(Request& request)
  {
    const auto path = url_path(request.target());
    const std::string_view rest = std::string_view(path).substr(std::string_view("/api/jobs/").size());
    const auto slash = rest.find("/outputs/");
    const auto id = rest.substr(0, slash);
    const auto key = slash == std::string_view::npos ? std::string_view() : rest.substr(slash + 9);
    if (!is_plain_word(id) || !is_plain_word(key)) {
      reply(plain(request, http::status::not_found, "not found: /api/jobs/ID/outputs/KEY"));
      return;
    }
    auto call = std::make_shared<DaemonCall>(
        server_->io_, server_->options_.socket, "job.get", Json{{"id", std::string(id)}},
        [self = shared_from_this(), request = std::move(request), key = std::string(key)](
            std::optional<Json> job, const std::string& error) {
          if (!job) {
            self->reply(self->plain(request, http::status::not_found, error));
            return;
          }
          const auto file = job_output_file(*job, key);
          if (!file) {
            self->reply(
                self->plain(request, http::status::not_found,
                            fmt::format("job {} lists no output {}", (*job)["id"].get<std::string>(), key)));
            return;
          }
          Response response{http::status::ok, request.version()};
          response.set(http::field::content_type, content_type(*file));
          response.set(http::field::content_disposition,
                       fmt::format("inline; filename=\"{}\"", file->filename().string()));
          response.body() = read_whole_file(*file);
          self->finish(request, response);
        });
    call->start();
  }

  /// POST /api/upload?name=FILE: stores the body as upload_dir/upload-RANDOM/FILE; the page then submits a
  /// job naming that path, which thermoformd validates like any other.
  void on_upload(Request& request)
  {
    const auto& dir = server_->options_.upload_dir;
    if (dir.empty()) {
      reply(plain(request, http::status::forbidden, "uploads are off (--upload-dir)"));
      return;
    }
    const auto name = query_value(request.target(), "name").value_or("");
    if (auto problem = upload_name_problem(name)) {
      reply(plain(request, http::status::bad_request, *problem));
      return;
    }
    // ?folder= adds a file to an earlier upload's folder (a job file and the files it names side by side);
    // only an existing folder directly in the upload directory, by its generated name.
    std::string folder_name;
    if (const auto given = query_value(request.target(), "folder")) {
      folder_name = std::string(*given);
      std::error_code ec;
      if (!is_upload_folder_name(folder_name) ||
          !std::filesystem::is_directory(std::filesystem::symlink_status(dir / folder_name, ec))) {
        reply(plain(request, http::status::bad_request,
                    fmt::format("folder \"{}\": not an upload folder of this server", folder_name)));
        return;
      }
    }
    try {
      if (folder_name.empty()) {
        folder_name = new_upload_folder_name();
        std::filesystem::create_directories(dir / folder_name);
      }
      const auto folder = dir / folder_name;
      write_file_atomically(folder, std::string(name), request.body());
      Response response{http::status::created, request.version()};
      response.set(http::field::content_type, "application/json");
      response.body() = Json{{"path", (folder / std::string(name)).string()},
                             {"folder", folder_name},
                             {"bytes", request.body().size()}}
                            .dump();
      finish(request, response);
    } catch (const std::exception& e) {
      spdlog::error("upload: {}", e.what());
      reply(plain(request, http::status::internal_server_error, e.what()));
    }
  }

  /// DELETE /api/uploads/NAME: the page drops an upload whose job the daemon rejected. Refused while a job
  /// names a file in it (the daemon's job.list decides, not the client).
  void on_delete_upload(Request& request)
  {
    const auto& dir = server_->options_.upload_dir;
    const auto name = url_path(request.target()).substr(std::string_view("/api/uploads/").size());
    if (dir.empty() || !is_upload_folder_name(name)) {
      reply(plain(request, http::status::not_found, "not found: /api/uploads/upload-XXXXXXXXXXXXXXXX"));
      return;
    }
    auto call = std::make_shared<DaemonCall>(
        server_->io_, server_->options_.socket, "job.list", Json::object(),
        [self = shared_from_this(), request = std::move(request), name, dir](std::optional<Json> list,
                                                                             const std::string& error) {
          if (!list) {
            self->reply(self->plain(request, http::status::service_unavailable, error));
            return;
          }
          if (upload_folder_in_use(*list, dir, name)) {
            self->reply(self->plain(request, http::status::conflict, fmt::format("{}: a job uses it", name)));
            return;
          }
          if (!remove_upload_folder(dir, name)) {
            self->reply(
                self->plain(request, http::status::not_found, fmt::format("{}: no such upload", name)));
            return;
          }
          spdlog::info("upload {} removed (no job uses it)", name);
          Response response{http::status::ok, request.version()};
          response.set(http::field::content_type, "application/json");
          response.body() = Json{{"removed", name}}.dump();
          self->finish(request, response);
        });
    call->start();
  }

  Response plain(const Request& request, http::status status, std::string_view text)
  {
    Response response{status, request.version() == 0 ? 11 : request.version()};
    response.set(http::field::content_type, "text/plain; charset=utf-8");
    response.body() = std::string(text) + "\n";
    response.keep_alive(false);
    response.prepare_payload();
    return response;
  }

  void finish(const Request& request, Response& response)
  {
    response.set(http::field::server, "thermoform-web");
    response.set("X-Content-Type-Options", "nosniff");
    response.keep_alive(request.keep_alive());
    if (request.method() == http::verb::head) {
      const auto size = response.body().size();
      response.body().clear();
      response.content_length(size);
    } else {
      response.prepare_payload();
    }
    reply(std::move(response));
  }

  void reply(Response response, bool keep_open = true)
  {
    auto message = std::make_shared<Response>(std::move(response));
    const bool again = keep_open && message->keep_alive();
    http::async_write(stream_, *message,
                      [self = shared_from_this(), message, again](const beast::error_code& ec, std::size_t) {
                        if (ec || !again) {
                          self->shutdown();
                          return;
                        }
                        self->read();
                      });
  }

  void shutdown()
  {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<ServerCore> server_;
};

// ---------------------------------------------------------------------------------------------------

void ServerCore::start()
{
  validate_options(options_);
  files_.emplace(options_.page_dir, options_.three_dir);
  boost::system::error_code ec;
  const auto address = net::ip::make_address(options_.listen_host, ec);
  if (ec) {
    throw std::runtime_error(fmt::format("--listen {}: not an IP address", options_.listen_host));
  }
  const tcp::endpoint endpoint(address, options_.listen_port);
  acceptor_.open(endpoint.protocol());
  acceptor_.set_option(net::socket_base::reuse_address(true));
  acceptor_.bind(endpoint, ec);
  if (ec) {
    throw std::runtime_error(
        fmt::format("--listen {}:{}: {}", options_.listen_host, options_.listen_port, ec.message()));
  }
  acceptor_.listen(net::socket_base::max_listen_connections);
  accept_more();
  if (!options_.upload_dir.empty()) {
    arm_upload_sweep();
  }
}

void ServerCore::arm_upload_sweep()
{
  sweep_timer_.expires_after(options_.upload_sweep_period);
  sweep_timer_.async_wait([self = shared_from_this()](const boost::system::error_code& ec) {
    if (!ec && !self->stopped_) {
      self->sweep_uploads();
    }
  });
}

/// Removes the upload folders whose time is up (uploads.hpp says when), then waits a period again.
void ServerCore::sweep_uploads()
{
  auto call = std::make_shared<DaemonCall>(
      io_, options_.socket, "job.list", Json::object(),
      [self = shared_from_this()](std::optional<Json> list, const std::string& error) {
        if (self->stopped_) {
          return;
        }
        if (list) {
          const auto& dir = self->options_.upload_dir;
          for (const auto& name : upload_folders_to_remove(
                   list_upload_folders(dir), *list, dir, WallClock::now(), self->options_.upload_retention)) {
            if (remove_upload_folder(dir, name)) {
              spdlog::info("upload {} removed (its jobs ended, or no job names it)", name);
            }
          }
        } else {
          spdlog::debug("upload sweep skipped: {}", error);
        }
        self->arm_upload_sweep();
      });
  call->start();
}

void ServerCore::accept_more()
{
  acceptor_.async_accept(
      [self = shared_from_this()](const boost::system::error_code& ec, tcp::socket socket) {
        if (self->stopped_) {
          return;
        }
        if (!ec) {
          std::make_shared<HttpSession>(std::move(socket), self)->read();
        }
        self->accept_more();
      });
}

void ServerCore::stop()
{
  stopped_ = true;
  boost::system::error_code ignored;
  acceptor_.close(ignored);
  sweep_timer_.cancel();
  auto sessions = sessions_;
  for (const auto& s : sessions) {
    s->close();
  }
  sessions_.clear();
}

WebServer::WebServer(net::io_context& io, WebOptions options)
    : impl_(std::make_shared<ServerCore>(io, std::move(options)))
{
}

WebServer::~WebServer()
{
  impl_->stopped_ = true;
}

void WebServer::start()
{
  impl_->start();
}

unsigned short WebServer::port() const
{
  return impl_->acceptor_.local_endpoint().port();
}

void WebServer::stop()
{
  impl_->stop();
}

std::size_t WebServer::clients() const
{
  return impl_->sessions_.size();
}

}  // namespace thermoform::web
