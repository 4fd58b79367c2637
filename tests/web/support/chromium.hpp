#pragma once
// Debian's headless Chromium driven over the DevTools protocol (its --remote-debugging-port WebSocket),
// with Beast as the WebSocket client: open a page, evaluate script in it, set a file input, screenshot.

#include <sys/socket.h>
#include <sys/time.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>
#include <stdexcept>
#include <string>
#include <thread>

#include "support/machine_rig.hpp"

namespace thermoform::web::testing {

namespace fs = std::filesystem;
using daemon_core::testing::ChildProcess;
using daemon_core::testing::run_command;
using daemon_core::testing::slurp;

/// The chromium binary, or "" when it is not installed.
inline std::string chromium_binary()
{
  for (const char* candidate : {"/usr/bin/chromium", "/usr/bin/chromium-browser"}) {
    if (fs::exists(candidate)) {
      return candidate;
    }
  }
  return {};
}

class Chromium {
 public:
  /// Starts headless Chromium with a fresh profile in dir; throws when its DevTools endpoint does not appear.
  explicit Chromium(const fs::path& dir) : ws_(io_)
  {
    fs::create_directories(dir / "profile");
    const auto log = dir / "chromium.log";
    process_ = std::make_unique<ChildProcess>(
        std::vector<std::string>{chromium_binary(), "--headless=new", "--no-sandbox", "--disable-gpu",
                                 "--no-first-run", "--disable-extensions", "--mute-audio",
                                 "--autoplay-policy=no-user-gesture-required", "--remote-debugging-port=0",
                                 "--remote-debugging-address=127.0.0.1", "--window-size=1280,1100",
                                 "--user-data-dir=" + (dir / "profile").string(), "about:blank"},
        log);
    const std::regex listening(R"(DevTools listening on ws://127\.0\.0\.1:(\d+)(/devtools/browser/\S+))");
    // Copied out of the match: its iterators point into the log text, which each try re-reads.
    std::string devtools_port;
    std::string devtools_path;
    for (int i = 0; i < 600 && devtools_port.empty(); ++i) {
      const auto text = slurp(log);
      if (std::smatch m; std::regex_search(text, m, listening)) {
        devtools_port = m[1];
        devtools_path = m[2];
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (devtools_port.empty()) {
      throw std::runtime_error("chromium did not start: " + slurp(log));
    }
    auto& socket = ws_.next_layer();
    socket.connect(
        {boost::asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(std::stoi(devtools_port))});
    timeval timeout{60, 0};
    ::setsockopt(socket.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
    ws_.read_message_max(std::size_t{64} << 20);
    ws_.handshake("127.0.0.1:" + devtools_port, devtools_path);
  }

  /// Opens url in a new tab and attaches to it; later calls act on that tab.
  void open(const std::string& url)
  {
    const auto target = call("Target.createTarget", {{"url", url}}, false);
    session_ = call("Target.attachToTarget", {{"targetId", target["targetId"]}, {"flatten", true}},
                    false)["sessionId"];
    call("Page.enable", nlohmann::json::object());
    call("Runtime.enable", nlohmann::json::object());
  }

  /// One DevTools command; its result. Throws with the protocol's error message.
  nlohmann::json call(const std::string& method, const nlohmann::json& params, bool in_tab = true)
  {
    nlohmann::json message{{"id", ++next_id_}, {"method", method}, {"params", params}};
    if (in_tab && !session_.empty()) {
      message["sessionId"] = session_;
    }
    ws_.write(boost::asio::buffer(message.dump()));
    for (;;) {
      boost::beast::flat_buffer buffer;
      ws_.read(buffer);
      auto reply = nlohmann::json::parse(boost::beast::buffers_to_string(buffer.data()));
      if (reply.contains("id") && reply["id"] == next_id_) {
        if (reply.contains("error")) {
          throw std::runtime_error(method + ": " + reply["error"].dump());
        }
        return reply["result"];
      }
    }
  }

  /// Evaluates a JavaScript expression in the page (awaiting a promise) and returns its value.
  nlohmann::json eval(const std::string& expression)
  {
    const auto r = call("Runtime.evaluate",
                        {{"expression", expression}, {"returnByValue", true}, {"awaitPromise", true}});
    if (r.contains("exceptionDetails")) {
      throw std::runtime_error("page script failed: " + expression + ": " + r["exceptionDetails"].dump());
    }
    return r["result"].value("value", nlohmann::json());
  }

  /// Polls a boolean expression until it holds (a script error counts as not yet); false after the timeout.
  bool wait_for(const std::string& expression, std::chrono::milliseconds timeout,
                std::chrono::milliseconds period = std::chrono::milliseconds(50))
  {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      try {
        if (eval("Boolean(" + expression + ")") == true) {
          return true;
        }
      } catch (const std::runtime_error&) {
        // The page is still loading (its elements are not there yet): poll again.
      }
      std::this_thread::sleep_for(period);
    }
    return false;
  }

  /// Sets an <input type=file> (by CSS selector) to a file on disk, as if the operator had chosen it.
  void set_file(const std::string& selector, const fs::path& file) { set_files(selector, {file}); }
  /// Sets an <input type=file multiple> to these files.
  void set_files(const std::string& selector, const std::vector<fs::path>& files)
  {
    const auto root = call("DOM.getDocument", nlohmann::json::object())["root"]["nodeId"];
    const auto node = call("DOM.querySelector", {{"nodeId", root}, {"selector", selector}})["nodeId"];
    nlohmann::json paths = nlohmann::json::array();
    for (const auto& f : files) {
      paths.push_back(f.string());
    }
    call("DOM.setFileInputFiles", {{"nodeId", node}, {"files", paths}});
  }

  /// Saves a PNG screenshot of the page.
  void screenshot(const fs::path& png)
  {
    const auto data = call("Page.captureScreenshot", {{"format", "png"}})["data"].get<std::string>();
    const auto b64 = png.string() + ".b64";
    std::ofstream(b64) << data;
    run_command("base64 -d " + b64 + " > " + png.string());
    fs::remove(b64);
  }

 private:
  boost::asio::io_context io_;
  boost::beast::websocket::stream<boost::asio::ip::tcp::socket> ws_;
  std::unique_ptr<ChildProcess> process_;
  std::string session_;
  int next_id_ = 0;
};

/// thermoform-web as a process in front of the rig's daemon; its URL from its first line of output.
class WebProcess {
 public:
  WebProcess(const fs::path& dir, const fs::path& socket, const fs::path& upload_dir)
  {
    fs::create_directories(upload_dir);
    const auto log = dir / "thermoform-web.log";
    process_ = std::make_unique<ChildProcess>(
        std::vector<std::string>{std::string(THERMOFORM_BINARY_DIR) + "/web/thermoform-web", "--socket",
                                 socket.string(), "--listen", "127.0.0.1:0", "--page-dir",
                                 std::string(THERMOFORM_SOURCE_DIR) + "/web/page", "--upload-dir",
                                 upload_dir.string()},
        log);
    const std::regex serving(R"(dashboard: (http://127\.0\.0\.1:(\d+)/))");
    for (int i = 0; i < 300 && url.empty(); ++i) {
      const auto text = slurp(log);
      if (std::smatch m; std::regex_search(text, m, serving)) {
        url = m[1];
        port = static_cast<unsigned short>(std::stoi(m[2]));
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (url.empty()) {
      throw std::runtime_error("thermoform-web did not start: " + slurp(log));
    }
  }
  std::string url;
  unsigned short port = 0;

 private:
  std::unique_ptr<ChildProcess> process_;
};

}  // namespace thermoform::web::testing
