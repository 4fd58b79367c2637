#pragma once
// thermoform-web in-process, in front of a fake thermoformd (a Unix socket that answers JSON-RPC lines),
// with small synchronous HTTP and WebSocket clients for the tests.

#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/local/stream_protocol.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include "thermoform/protocol/framing.hpp"
#include "thermoform/protocol/jsonrpc.hpp"
#include "thermoform/web/server.hpp"

namespace thermoform::web::testing {

namespace fs = std::filesystem;
namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using local = net::local::stream_protocol;
using Json = nlohmann::json;

/// Answers every request with {method, params}; job.get from `jobs`; "test.flood" {count, bytes, first}
/// sends notifications seq = first (default 0) .. count - 1 to every connection. Runs on its own thread.
class FakeDaemon {
 public:
  explicit FakeDaemon(fs::path socket_path) : path_(std::move(socket_path)), acceptor_(io_)
  {
    fs::remove(path_);
    acceptor_.open();
    acceptor_.bind(local::endpoint(path_.string()));
    acceptor_.listen();
    accept();
    thread_ = std::thread([this] { io_.run(); });
  }
  ~FakeDaemon()
  {
    net::post(io_, [this] {
      acceptor_.close();
      for (auto& c : connections_) {
        boost::system::error_code ignored;
        c->socket.close(ignored);
      }
    });
    io_.stop();
    thread_.join();
    fs::remove(path_);
  }

  std::mutex mutex;
  std::map<std::string, Json> jobs;  ///< job.get answers, by id
  std::optional<Json> job_list;      ///< job.list's answer when set (otherwise the echo)
  std::atomic<int> accepted{0};

  /// Sends one notification line to every connection (from the test thread).
  void broadcast(const std::string& method, const Json& params)
  {
    auto line = protocol::make_notification(method, params);
    net::post(io_, [this, line] {
      for (auto& c : connections_) {
        c->send(line);
      }
    });
  }

 private:
  /// Like thermoformd's sessions: an asynchronous, bounded outgoing queue; over the cap it disconnects.
  struct Connection : std::enable_shared_from_this<Connection> {
    explicit Connection(local::socket s)
        : socket(std::move(s)), splitter([this](std::string_view l) { lines.emplace_back(l); }, [] {})
    {
    }
    void send(std::string line)
    {
      if (!socket.is_open()) {
        return;
      }
      if (queued + line.size() > max_queue_bytes) {
        boost::system::error_code ignored;
        socket.close(ignored);
        return;
      }
      queued += line.size();
      queue.push_back(std::move(line));
      write_more();
    }
    void write_more()
    {
      if (writing || queue.empty() || !socket.is_open()) {
        return;
      }
      writing = true;
      net::async_write(socket, net::buffer(queue.front()),
                       [self = shared_from_this()](const boost::system::error_code& ec, std::size_t) {
                         self->writing = false;
                         if (ec) {
                           return;
                         }
                         self->queued -= self->queue.front().size();
                         self->queue.pop_front();
                         self->write_more();
                       });
    }
    local::socket socket;
    std::array<char, 65536> buffer{};
    std::vector<std::string> lines;
    protocol::LineSplitter splitter;
    std::deque<std::string> queue;
    std::size_t queued = 0;
    std::size_t max_queue_bytes = std::size_t{16} << 20;
    bool writing = false;
  };

  void accept()
  {
    acceptor_.async_accept([this](const boost::system::error_code& ec, local::socket s) {
      if (ec) {
        return;
      }
      ++accepted;
      auto c = std::make_shared<Connection>(std::move(s));
      connections_.insert(c);
      read(c);
      accept();
    });
  }

  void read(const std::shared_ptr<Connection>& c)
  {
    c->socket.async_read_some(net::buffer(c->buffer),
                              [this, c](const boost::system::error_code& ec, std::size_t n) {
                                if (ec) {
                                  connections_.erase(c);
                                  return;
                                }
                                c->splitter.feed(std::string_view(c->buffer.data(), n));
                                auto lines = std::move(c->lines);
                                c->lines.clear();
                                for (const auto& line : lines) {
                                  answer(*c, line);
                                }
                                read(c);
                              });
  }

  /// Sends notifications seq first..count-1 to every connection, 10 each millisecond (a forming job's
  /// notifications come spread over time, not in one burst).
  void flood(int count, std::size_t bytes, int first)
  {
    const std::string filler(bytes, 'x');
    int seq = first;
    for (; seq < count && seq < first + 10; ++seq) {
      auto note = protocol::make_notification("test.note", {{"seq", seq}, {"filler", filler}});
      for (auto& c : connections_) {
        c->send(note);
      }
    }
    if (seq < count) {
      auto timer = std::make_shared<net::steady_timer>(io_, std::chrono::milliseconds(1));
      timer->async_wait([this, timer, count, bytes, seq](const boost::system::error_code& ec) {
        if (!ec) {
          flood(count, bytes, seq);
        }
      });
    }
  }

  void answer(Connection& c, const std::string& line)
  {
    std::string reply;
    try {
      const auto request = protocol::parse_request(line);
      if (request.method == "test.flood") {
        flood(request.params["count"], request.params["bytes"], request.params.value("first", 0));
        reply = protocol::make_result(*request.id, {{"started", true}});
      } else if (request.method == "job.get") {
        std::lock_guard lock(mutex);
        const auto it = jobs.find(request.params["id"].get<std::string>());
        reply = it == jobs.end()
                    ? protocol::make_error(*request.id, protocol::ErrorCode::job_not_found, "no job")
                    : protocol::make_result(*request.id, it->second);
      } else if (request.method == "job.list" && request.id && job_list_answer()) {
        reply = protocol::make_result(*request.id, *job_list_answer());
      } else if (request.id) {
        reply = protocol::make_result(*request.id, {{"method", request.method}, {"params", request.params}});
      }
    } catch (const protocol::RpcError& e) {
      reply = protocol::make_error(nullptr, e.code(), e.what());
    }
    if (!reply.empty()) {
      c.send(reply);
    }
  }

  std::optional<Json> job_list_answer()
  {
    std::lock_guard lock(mutex);
    return job_list;
  }

  fs::path path_;
  net::io_context io_;
  local::acceptor acceptor_;
  std::set<std::shared_ptr<Connection>> connections_;
  std::thread thread_;
};

/// A temporary directory with a page, a fake three.js tree and an upload directory.
inline fs::path make_test_dir(const std::string& name)
{
  auto dir = fs::temp_directory_path() / ("tfweb_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir / "page");
  fs::create_directories(dir / "three/build");
  fs::create_directories(dir / "three/examples/jsm/loaders");
  fs::create_directories(dir / "three/examples/jsm/controls");
  fs::create_directories(dir / "uploads");
  std::ofstream(dir / "page/index.html") << "<!doctype html><title>dashboard</title>";
  std::ofstream(dir / "page/app.js") << "export const x = 1;";
  std::ofstream(dir / "three/build/three.module.js") << "export const REVISION = '111';";
  std::ofstream(dir / "three/build/secret.txt") << "not served";
  std::ofstream(dir / "three/examples/jsm/loaders/GLTFLoader.js") << "export class GLTFLoader {}";
  std::ofstream(dir / "three/examples/jsm/controls/OrbitControls.js") << "export class OrbitControls {}";
  return dir;
}

/// The daemon, the server on a free loopback port, and their threads.
class WebRig {
 public:
  fs::path dir;
  WebOptions options;
  std::unique_ptr<FakeDaemon> daemon;
  net::io_context io;
  std::unique_ptr<WebServer> server;
  std::thread thread;

  explicit WebRig(const std::string& name, bool with_daemon = true) : dir(make_test_dir(name))
  {
    options.socket = dir / "d.sock";
    options.listen_port = 0;
    options.page_dir = dir / "page";
    options.three_dir = dir / "three";
    options.upload_dir = dir / "uploads";
    if (with_daemon) {
      daemon = std::make_unique<FakeDaemon>(options.socket);
    }
  }
  void start()
  {
    server = std::make_unique<WebServer>(io, options);
    server->start();
    thread = std::thread([this] {
      auto guard = net::make_work_guard(io);
      io.run();
    });
  }
  ~WebRig()
  {
    if (server) {
      net::post(io, [this] { server->stop(); });
      io.stop();
      thread.join();
      server.reset();
    }
    daemon.reset();
    fs::remove_all(dir);
  }
  [[nodiscard]] std::string host() const { return "127.0.0.1:" + std::to_string(server->port()); }
  [[nodiscard]] std::string origin() const { return "http://" + host(); }

  /// Runs fn on the server's thread and waits for its result.
  template <typename F>
  auto on_loop(F fn) -> decltype(fn())
  {
    std::packaged_task<decltype(fn())()> task(std::move(fn));
    auto future = task.get_future();
    net::post(io, [&task] { task(); });
    return future.get();
  }

  /// The status of a WebSocket upgrade request to /ws with these extra headers (101 when accepted).
  unsigned upgrade_status(const std::map<std::string, std::string>& headers)
  {
    auto all = headers;
    all["Connection"] = "Upgrade";
    all["Upgrade"] = "websocket";
    all["Sec-WebSocket-Version"] = "13";
    all["Sec-WebSocket-Key"] = "dGhlIHNhbXBsZSBub25jZQ==";
    return request(http::verb::get, "/ws", all).result_int();
  }

  /// One HTTP request on a fresh connection; headers as name -> value.
  http::response<http::string_body> request(http::verb verb, const std::string& target,
                                            const std::map<std::string, std::string>& headers = {},
                                            std::string body = {})
  {
    net::io_context client_io;
    tcp::socket socket(client_io);
    socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), server->port()));
    http::request<http::string_body> req{verb, target, 11};
    req.set(http::field::host, host());
    for (const auto& [k, v] : headers) {
      req.set(k, v);
    }
    req.body() = std::move(body);
    req.prepare_payload();
    http::write(socket, req);
    beast::flat_buffer buffer;
    http::response_parser<http::string_body> parser;
    parser.body_limit(std::size_t{256} << 20);
    beast::error_code ec;
    http::read(socket, buffer, parser, ec);
    return parser.release();
  }
};

/// A blocking WebSocket client with a receive timeout (5 s unless told), so a lost message fails the test
/// instead of hanging. The handshake and every read are asynchronous operations run on the client's own
/// io_context with that deadline: a blocking read on a socket with SO_RCVTIMEO fails with EINTR when the
/// process is stopped and continued (signal(7)), and that ended a browser's stream in the middle of a job
/// on a loaded machine; Asio's reactor resumes its wait instead.
class WsClient {
 public:
  WsClient(unsigned short port, const std::string& origin,
           const std::map<std::string, std::string>& headers = {}, int receive_buffer_bytes = 0,
           int receive_timeout_seconds = 5)
      : ws_(io_), timeout_(std::chrono::seconds(receive_timeout_seconds))
  {
    auto& socket = ws_.next_layer();
    socket.open(tcp::v4());
    if (receive_buffer_bytes > 0) {
      socket.set_option(net::socket_base::receive_buffer_size(receive_buffer_bytes));
    }
    socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    ws_.set_option(websocket::stream_base::decorator([origin, headers](websocket::request_type& req) {
      if (!origin.empty()) {
        req.set(http::field::origin, origin);
      }
      for (const auto& [k, v] : headers) {
        req.set(k, v);
      }
    }));
    bool done = false;
    ws_.async_handshake(response_, "127.0.0.1:" + std::to_string(port), "/ws",
                        [&](const beast::error_code& ec) {
                          error_ = ec;
                          done = true;
                        });
    if (!run_until(done)) {
      error_ = beast::error::timeout;
    }
  }
  [[nodiscard]] bool connected() const { return !error_; }
  [[nodiscard]] unsigned status() const { return response_.result_int(); }
  void send(const std::string& text) { ws_.write(net::buffer(text)); }
  /// The next message as JSON, or nullopt when the connection closed or nothing came in the timeout.
  std::optional<Json> next()
  {
    beast::flat_buffer buffer;
    beast::error_code ec;
    bool done = false;
    ws_.async_read(buffer, [&](const beast::error_code& e, std::size_t) {
      ec = e;
      done = true;
    });
    if (!run_until(done)) {
      read_error_ = "nothing within the receive timeout";
      return std::nullopt;
    }
    if (ec) {
      read_error_ = ec.message();
      return std::nullopt;
    }
    return Json::parse(beast::buffers_to_string(buffer.data()));
  }
  /// Why the last next() gave nullopt (the read's error), for a failing test to print.
  [[nodiscard]] const std::string& read_error() const { return read_error_; }
  /// The next message that is not the bridge's own "web.daemon" notice.
  std::optional<Json> next_from_daemon()
  {
    for (;;) {
      auto m = next();
      if (!m || !m->contains("method") || (*m)["method"] != "web.daemon") {
        return m;
      }
    }
  }
  websocket::stream<tcp::socket>& stream() { return ws_; }

 private:
  // Runs the one pending operation until `done` or the deadline; past the deadline cancels it and waits
  // for its handler. False when the deadline passed.
  bool run_until(const bool& done)
  {
    io_.restart();
    io_.run_for(timeout_);
    if (done) {
      return true;
    }
    beast::error_code ignored;
    ws_.next_layer().cancel(ignored);
    io_.restart();
    io_.run();
    return false;
  }

  net::io_context io_;
  websocket::stream<tcp::socket> ws_;
  std::chrono::steady_clock::duration timeout_;
  websocket::response_type response_;
  beast::error_code error_;
  std::string read_error_;
};

}  // namespace thermoform::web::testing
