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
#include "thermoform/web/config.hpp"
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
  tw::WebSettings cli;
  cli.page_dir = std::filesystem::exists(THERMOFORM_WEB_DEFAULT_PAGE_DIR "/index.html")
                     ? THERMOFORM_WEB_DEFAULT_PAGE_DIR
                     : THERMOFORM_WEB_SOURCE_PAGE_DIR;
  const tw::WebSettings defaults = cli;
  std::string config_file;
  app.add_option("--config", config_file,
                 "a JSON file with any of these options as keys (token_file, ...); the command line wins");
  // Each option with how it overrides a config file's value, so that only options given on the
  // command line replace the file's.
  std::vector<std::pair<CLI::Option*, void (*)(tw::WebSettings&, const tw::WebSettings&)>> options_table;
  auto add = [&](CLI::Option* option, void (*take)(tw::WebSettings&, const tw::WebSettings&)) {
    options_table.emplace_back(option, take);
    return option;
  };
  add(app.add_option("--socket", cli.socket, "thermoformd's socket"), [](auto& to, const auto& from) {
    to.socket = from.socket;
  })->capture_default_str();
  add(app.add_option("--listen", cli.listen, "HOST:PORT to serve on (a non-loopback HOST needs a token)"),
      [](auto& to, const auto& from) { to.listen = from.listen; })
      ->capture_default_str();
  add(app.add_option("--token-file", cli.token_file,
                     "file whose first line is the access token (without one, a non-loopback address gets a "
                     "generated token, printed once)"),
      [](auto& to, const auto& from) { to.token_file = from.token_file; });
  add(app.add_option("--page-dir", cli.page_dir, "the page's files"), [](auto& to, const auto& from) {
    to.page_dir = from.page_dir;
  })->capture_default_str();
  add(app.add_option("--three-dir", cli.three_dir, "Debian's three.js (libjs-three)"), [](auto& to,
                                                                                          const auto& from) {
    to.three_dir = from.three_dir;
  })->capture_default_str();
  add(app.add_option("--upload-dir", cli.upload_dir,
                     "where uploads go: a directory inside thermoformd's allowed_roots (none: no uploads)"),
      [](auto& to, const auto& from) { to.upload_dir = from.upload_dir; });
  add(app.add_option("--max-upload-mib", cli.max_upload_mib, "largest upload"),
      [](auto& to, const auto& from) { to.max_upload_mib = from.max_upload_mib; })
      ->capture_default_str()
      ->check(CLI::Range(tw::min_upload_mib, tw::max_upload_mib));
  add(app.add_option("--max-client-queue-kib", cli.max_client_queue_kib,
                     "a browser with more unsent data is dropped"),
      [](auto& to, const auto& from) { to.max_client_queue_kib = from.max_client_queue_kib; })
      ->capture_default_str()
      ->check(CLI::Range(tw::min_client_queue_kib, tw::max_client_queue_kib));
  add(app.add_option("--allow-origin", cli.allow_origin,
                     "an Origin accepted besides the page's own (repeatable)"),
      [](auto& to, const auto& from) { to.allow_origin = from.allow_origin; });
  add(app.add_option("--keep-uploads-hours", cli.keep_uploads_hours,
                     "an upload folder goes this long after its job ended (at once if the daemon rejected "
                     "the job)"),
      [](auto& to, const auto& from) { to.keep_uploads_hours = from.keep_uploads_hours; })
      ->capture_default_str()
      ->check(CLI::Range(0.0, tw::max_keep_uploads_hours));
  CLI11_PARSE(app, argc, argv);

  if (std::getenv("JOURNAL_STREAM") != nullptr) {
    spdlog::set_pattern("%v");
  }
  spdlog::set_default_logger(spdlog::stderr_color_mt("thermoform-web"));
  try {
    tw::WebSettings settings = cli;
    if (!config_file.empty()) {
      settings = defaults;
      tw::read_web_config(config_file, settings);
      for (const auto& [option, take] : options_table) {
        if (option->count() > 0) {
          take(settings, cli);
        }
      }
    }
    tw::WebOptions options;
    options.socket = settings.socket;
    std::tie(options.listen_host, options.listen_port) = split_listen(settings.listen);
    if (!settings.token_file.empty()) {
      options.token = tw::read_token_file(settings.token_file);
    } else if (!tw::is_loopback(options.listen_host)) {
      options.token = tw::generate_token();
      std::cout << "access token (printed once; use --token-file to keep one): " << options.token
                << std::endl;
    }
    options.allowed_origins = settings.allow_origin;
    options.page_dir = settings.page_dir;
    options.three_dir =
        std::filesystem::is_directory(settings.three_dir) ? std::filesystem::path(settings.three_dir) : "";
    options.upload_dir = settings.upload_dir;
    options.max_upload_bytes = static_cast<std::size_t>(settings.max_upload_mib * 1024 * 1024);
    options.max_client_queue_bytes = static_cast<std::size_t>(settings.max_client_queue_kib) * 1024;
    options.upload_retention.after_job_end =
        std::chrono::seconds(static_cast<std::int64_t>(settings.keep_uploads_hours * 3600.0));

    boost::asio::io_context io(1);
    tw::WebServer server(io, options);
    server.start();
    const auto url =
        fmt::format("http://{}:{}/",
                    options.listen_host.find(':') != std::string::npos ? "[" + options.listen_host + "]"
                                                                       : options.listen_host,
                    server.port());
    spdlog::info("serving {} on {} (thermoformd at {})", settings.page_dir, url, settings.socket);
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
