// thermoform-web's config file: the command line's keys, read strictly, each error one line naming the
// file and the key.
#include "thermoform/web/config.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "thermoform/base/strict_json.hpp"

#include "shared/run_command.hpp"

namespace fs = std::filesystem;
using thermoform::web::read_web_config;
using thermoform::web::WebSettings;

namespace {

fs::path write_config(const std::string& name, const std::string& text)
{
  const auto dir = fs::temp_directory_path() / ("tfweb_config_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const auto file = dir / name;
  std::ofstream(file) << text;
  return file;
}

std::string config_error(const std::string& text)
{
  const auto file = write_config("bad.json", text);
  WebSettings settings;
  try {
    read_web_config(file, settings);
  } catch (const thermoform::base::JsonError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(WebConfig, KeysPresentReplaceTheirFieldsAndPathsResolveBesideTheFile)
{
  const auto file = write_config("web.json", R"({
    "socket": "run/d.sock",
    "listen": "0.0.0.0:9000",
    "token_file": "/etc/thermoform/web-token",
    "upload_dir": "/var/lib/thermoform/spool/web",
    "max_upload_mib": 8,
    "max_client_queue_kib": 512,
    "allow_origin": ["https://former.example"],
    "keep_uploads_hours": 24
  })");
  WebSettings settings;
  settings.page_dir = "/page";
  read_web_config(file, settings);
  EXPECT_EQ(settings.socket, (file.parent_path() / "run/d.sock").string());
  EXPECT_EQ(settings.listen, "0.0.0.0:9000");
  EXPECT_EQ(settings.token_file, "/etc/thermoform/web-token");
  EXPECT_EQ(settings.upload_dir, "/var/lib/thermoform/spool/web");
  EXPECT_EQ(settings.max_upload_mib, 8.0);
  EXPECT_EQ(settings.max_client_queue_kib, 512);
  EXPECT_EQ(settings.allow_origin, std::vector<std::string>{"https://former.example"});
  EXPECT_EQ(settings.keep_uploads_hours, 24.0);
  EXPECT_EQ(settings.page_dir, "/page") << "a key not in the file keeps its value";
  EXPECT_EQ(settings.three_dir, WebSettings{}.three_dir);
}

TEST(WebConfig, ShippedExampleReads)
{
  WebSettings settings;
  read_web_config(fs::path(THERMOFORM_SOURCE_DIR) / "config/web.json", settings);
  EXPECT_EQ(settings.socket, "/run/thermoform/thermoformd.sock");
  EXPECT_EQ(settings.upload_dir, "/var/lib/thermoform/spool/web");
}

TEST(WebConfig, ErrorsAreOneLineNamingTheFileAndTheKey)
{
  const auto file = write_config("bad.json", "").string();
  EXPECT_EQ(config_error(R"({"listen": "127.0.0.1:8080", "upload_directory": "/tmp"})"),
            file + ": upload_directory: unknown key");
  EXPECT_EQ(config_error(R"({"max_upload_mib": "8"})"),
            file + ": max_upload_mib: expected a number, got string");
  EXPECT_NE(config_error(R"({"max_upload_mib": 0})").find(file + ": max_upload_mib: "), std::string::npos);
  EXPECT_NE(config_error(R"({"max_client_queue_kib": 16.5})").find(file + ": max_client_queue_kib: "),
            std::string::npos);
  EXPECT_NE(config_error(R"({"keep_uploads_hours": -1})").find(file + ": keep_uploads_hours: "),
            std::string::npos);
  EXPECT_EQ(config_error(R"({"allow_origin": ["a", 2]})"),
            file + ": allow_origin[1]: expected a string, got number");
  EXPECT_NE(config_error(R"({"listen": "a", "listen": "b"})").find("listen"), std::string::npos)
      << "a key written twice";
  const auto syntax = config_error("{\"listen\": }");
  EXPECT_NE(syntax.find(file), std::string::npos) << syntax;
  EXPECT_NE(syntax.find("line 1"), std::string::npos) << syntax;
  for (const auto* text : {R"({"x": 1})", R"({"max_upload_mib": "8"})", "{"}) {
    const auto message = config_error(text);
    EXPECT_EQ(message.find('\n'), std::string::npos) << "one line: " << message;
  }
}

// thermoform-web itself: a bad file stops it with that one line and exit 2; an option on the command line
// wins over the file's key (here both name a token file that is not there, and the error says whose).
TEST(WebConfig, TheProgramStopsOnABadFileAndTheCommandLineWins)
{
  const std::string binary = THERMOFORM_BINARY_DIR "/web/thermoform-web";
  if (!fs::exists(binary)) {
    GTEST_SKIP() << "thermoform-web is not built";
  }
  const auto bad = write_config("typo.json", R"({"listen": "127.0.0.1:0", "max_uploads_mib": 8})");
  auto run = thermoform::testing::run_command(binary + " --config " + bad.string());
  EXPECT_EQ(WEXITSTATUS(run.status), 2) << run.text;
  EXPECT_NE(run.text.find(bad.string() + ": max_uploads_mib: unknown key"), std::string::npos) << run.text;
  EXPECT_EQ(std::count(run.text.begin(), run.text.end(), '\n'), 1) << "one line: " << run.text;

  const auto file =
      write_config("tokens.json", R"({"listen": "127.0.0.1:0", "token_file": "/nonexistent/from-file"})");
  run = thermoform::testing::run_command(binary + " --config " + file.string());
  EXPECT_EQ(WEXITSTATUS(run.status), 2) << run.text;
  EXPECT_NE(run.text.find("/nonexistent/from-file"), std::string::npos) << run.text;
  run = thermoform::testing::run_command(binary + " --config " + file.string() +
                                         " --token-file /nonexistent/from-command-line");
  EXPECT_EQ(WEXITSTATUS(run.status), 2) << run.text;
  EXPECT_NE(run.text.find("/nonexistent/from-command-line"), std::string::npos) << run.text;
  EXPECT_EQ(run.text.find("from-file"), std::string::npos) << run.text;
}
