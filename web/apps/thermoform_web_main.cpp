// thermoform-web: the operator's dashboard in a browser, bridged to thermoformd's socket (docs/web.md).
#include <fmt/format.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "thermoform/web/access.hpp"
#include "thermoform/web/server.hpp"

namespace tw = thermoform::web;

namespace {

/// "HOST:PORT" or "[V6]:PORT" -> host and port; throws naming the option.
std::pair<std::string, unsigned short> split_listen(const std::string& text)
{
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon + 1 == text.size()) {
    throw std::runtime_error(fmt::format("--listen {}: expected HOST:PORT", text));
  }
  std::string host = text.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  const std::string port_text = text.substr(colon + 1);
  char* end = nullptr;
  const long port = std::strtol(port_text.c_str(), &end, 10);
  if (*end != '\0' || port < 0 || port > 65535) {
    throw std::runtime_error(fmt::format("--listen {}: the port must be 0-65535", text));
  }
  return {host, static_cast<unsigned short>(port)};
}

}  // namespace

int main(int argc, char** argv)
{
  CLI::App app{"thermoform-web: the operator's dashboard over thermoformd's socket"};
  std::string socket = "/run/thermoform/thermoformd.sock";
  std::string listen = "127.0.0.1:8080";
  std::string token_file;
  std::string page_dir = std::filesystem::exists(THERMOFORM_WEB_DEFAULT_PAGE_DIR "/index.html")
                             ? THERMOFORM_WEB_DEFAULT_PAGE_DIR
                             : THERMOFORM_WEB_SOURCE_PAGE_DIR;
  std::string three_dir = "/usr/share/javascript/three";
  std::string upload_dir;
  double max_upload_mib = 64;
  std::size_t max_queue_kib = 4096;
  std::vector<std::string> origins;
  app.add_option("--socket", socket, "thermoformd's socket")->capture_default_str();
  app.add_option("--listen", listen, "HOST:PORT to serve on (a non-loopback HOST needs a token)")
      ->capture_default_str();
  app.add_option("--token-file", token_file,
                 "file whose first line is the access token (without one, a non-loopback address gets a "
                 "generated token, printed once)");
  app.add_option("--page-dir", page_dir, "the page's files")->capture_default_str();
  app.add_option("--three-dir", three_dir, "Debian's three.js (libjs-three)")->capture_default_str();
  app.add_option("--upload-dir", upload_dir,
                 "where uploads go: a directory inside thermoformd's allowed_roots (none: no uploads)");
  app.add_option("--max-upload-mib", max_upload_mib, "largest upload")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 4096.0));
  app.add_option("--max-client-queue-kib", max_queue_kib, "a browser with more unsent data is dropped")
      ->capture_default_str()
      ->check(CLI::Range(std::size_t{16}, std::size_t{1} << 20));
  app.add_option("--allow-origin", origins, "an Origin accepted besides the page's own (repeatable)");
  CLI11_PARSE(app, argc, argv);

  if (std::getenv("JOURNAL_STREAM") != nullptr) {
    spdlog::set_pattern("%v");
  }
  spdlog::set_default_logger(spdlog::stderr_color_mt("thermoform-web"));
  try {
    tw::WebOptions options;
    options.socket = socket;
    std::tie(options.listen_host, options.listen_port) = split_listen(listen);
    if (!token_file.empty()) {
      options.token = tw::read_token_file(token_file);
    } else if (!tw::is_loopback(options.listen_host)) {
      options.token = tw::generate_token();
      std::cout << "access token (printed once; use --token-file to keep one): " << options.token
                << std::endl;
    }
    options.allowed_origins = origins;
    options.page_dir = page_dir;
    options.three_dir = std::filesystem::is_directory(three_dir) ? std::filesystem::path(three_dir) : "";
    options.upload_dir = upload_dir;
    options.max_upload_bytes = static_cast<std::size_t>(max_upload_mib * 1024 * 1024);
    options.max_client_queue_bytes = max_queue_kib * 1024;

    boost::asio::io_context io(1);
    tw::WebServer server(io, options);
    server.start();
    const auto url =
        fmt::format("http://{}:{}/",
                    options.listen_host.find(':') != std::string::npos ? "[" + options.listen_host + "]"
                                                                       : options.listen_host,
                    server.port());
    spdlog::info("serving {} on {} (thermoformd at {})", page_dir, url, socket);
    std::cout << "dashboard: " << url << (options.token.empty() ? "" : "?token=" + options.token)
              << std::endl;
    boost::asio::signal_set signals(io, SIGINT, SIGTERM);
    signals.async_wait([&](const boost::system::error_code&, int) {
      server.stop();
      io.stop();
    });
    io.run();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
  return 0;
}
