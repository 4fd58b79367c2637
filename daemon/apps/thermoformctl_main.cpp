// thermoformctl: the operator's command line, a client of thermoformd's socket.
//
// Exit codes: 0 success; 1 the daemon refused (the JSON-RPC error is printed as one line);
// 2 bad usage or an unreadable job file; 3 the daemon cannot be reached (the socket path is named);
// 4 `watch ID` saw the job end failed, cancelled or interrupted.
#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "thermoform/base/strict_json.hpp"
#include "thermoform/daemon_core/rpc_client.hpp"
#include "thermoform/drivers/serial.hpp"
#include "thermoform/protocol/version.hpp"

namespace {

using thermoform::daemon_core::ConnectionError;
using thermoform::daemon_core::RpcClient;
using thermoform::protocol::Json;
using thermoform::protocol::RpcError;

constexpr int exit_refused = 1;
constexpr int exit_usage = 2;
constexpr int exit_unreachable = 3;
constexpr int exit_job_failed = 4;

struct Options {
  std::string socket;
  bool json = false;
};

std::string yes_no(bool b)
{
  return b ? "on" : "off";
}

void print_status(const Json& s)
{
  const auto& in = s["inputs"];
  fmt::print("machine: {}{}\n", s["faulted"].get<bool>() ? "FAULTED: " : "ok",
             s["faulted"].get<bool>() ? s["fault_reason"].get<std::string>() : "");
  fmt::print("step:    {}{}\n", s["step"].get<std::string>(),
             s["job"].is_string() ? " (job " + s["job"].get<std::string>() + ")" : "");
  if (s["remaining_seconds"].is_number()) {
    fmt::print("left:    {:.1f} s\n", s["remaining_seconds"].get<double>());
  }
  fmt::print("heater:  {}   pump: {}\n", yes_no(s["heater"]), yes_no(s["pump"]));
  fmt::print(
      "inputs:  {} clip {:.1f} mm, container {}, e-stop {}\n",
      in["connected"].get<bool>() ? "connected," : "NOT CONNECTED (" + in["error"].get<std::string>() + "),",
      in["clip_height_mm"].get<double>(), in["container_present"].get<bool>() ? "in" : "out",
      in["estop_pressed"].get<bool>() ? "PRESSED" : "released");
  if (in.contains("sheet_temperature_c")) {
    fmt::print("sheet:   {:.1f} C\n", in["sheet_temperature_c"].get<double>());
  }
  if (s["prompt"].is_object()) {
    fmt::print("prompt:  {} {}: {}\n", s["prompt"]["id"].get<std::string>(),
               s["prompt"]["step"].get<std::string>(), s["prompt"]["text"].get<std::string>());
  }
}

void print_job_line(const Json& j)
{
  std::string extra = j["reason"].get<std::string>();
  if (j["state"] == "planning") {
    extra = fmt::format("{:.0f}%", 100.0 * j["progress"].get<double>());
  }
  fmt::print("{:<6} {:<12} {:<10} {}{}\n", j["id"].get<std::string>(), j["state"].get<std::string>(),
             j["job"]["material"].get<std::string>(), j["job"]["model"].get<std::string>(),
             extra.empty() ? "" : "  (" + extra + ")");
}

void print_job(const Json& j)
{
  print_job_line(j);
  if (j.contains("outputs") && j["outputs"].is_object()) {
    for (const auto& [key, value] : j["outputs"].items()) {
      fmt::print("  {}: {}\n", key, value.is_string() ? value.get<std::string>() : value.dump());
    }
  }
  if (j.contains("findings") && j["findings"].is_array() && !j["findings"].empty()) {
    fmt::print("  formability findings:\n");
    for (const auto& f : j["findings"]) {
      fmt::print("    {:<8} {}\n", f.value("severity", ""), f.value("message", ""));
    }
  }
  if (j.contains("history")) {
    for (const auto& h : j["history"]) {
      fmt::print("  - {}{}\n", h["state"].get<std::string>(),
                 h["reason"].get<std::string>().empty() ? "" : ": " + h["reason"].get<std::string>());
    }
  }
}

void print_profiles(const Json& r)
{
  fmt::print("materials:\n");
  for (const auto& m : r["materials"]) {
    fmt::print("  {:<16} {:.2f} mm sheet, heat {:.0f} s, transfer <= {:.0f} s, vacuum {:.0f} s\n",
               m["name"].get<std::string>(), m["thickness_mm"].get<double>(), m["heat_seconds"].get<double>(),
               m["transfer_limit_seconds"].get<double>(), m["vacuum_hold_seconds"].get<double>());
  }
  fmt::print("machines:\n");
  for (const auto& m : r["machines"]) {
    fmt::print(
        "  {:<16} working area {:.0f} x {:.0f} mm, sheet {:.0f} x {:.0f} mm, draw depth <= {:.0f} mm\n",
        m["name"].get<std::string>(), m["working_area_x_mm"].get<double>(),
        m["working_area_y_mm"].get<double>(), m["sheet_x_mm"].get<double>(), m["sheet_y_mm"].get<double>(),
        m["max_draw_depth_mm"].get<double>());
  }
  for (const auto& p : r["problems"]) {
    fmt::print("not loadable: {}\n", p["message"].get<std::string>());
  }
}

bool is_final(const std::string& state)
{
  return state == "done" || state == "failed" || state == "cancelled" || state == "interrupted";
}

int watch(RpcClient& client, const Options& options, const std::string& id, const std::string& until)
{
  Json params = Json::object();
  if (!id.empty()) {
    params["job"] = id;
  }
  (void)client.call("events.subscribe", params);
  if (!id.empty()) {
    const auto job = client.call("job.get", {{"id", id}});
    const std::string state = job["state"];
    if (!options.json) {
      fmt::print("job {}: {}\n", id, state);
    }
    if (state == until) {
      return 0;
    }
    if (is_final(state)) {
      return state == "done" ? 0 : exit_job_failed;
    }
  }
  bool bar_open = false;
  auto end_bar = [&] {
    if (bar_open) {
      std::cout << "\n";
      bar_open = false;
    }
  };
  for (;;) {
    auto note = client.next_notification(std::chrono::hours(24));
    if (!note) {
      continue;
    }
    const Json& p = note->params;
    if (options.json) {
      std::cout << Json{{"method", note->method}, {"params", p}}.dump() << std::endl;
    } else if (note->method == "job.progress" && p["phase"] == "planning") {
      const double f = p.value("fraction", 0.0);
      const int filled = static_cast<int>(std::lround(f * 30));
      std::cout << fmt::format("\rplanning {} [{}{}] {:3.0f}% {:<30}", p["id"].get<std::string>(),
                               std::string(filled, '#'), std::string(30 - filled, ' '), f * 100.0,
                               p.value("message", std::string()).substr(0, 30))
                << std::flush;
      bar_open = true;
    } else if (note->method == "job.progress") {
      std::cout << fmt::format("\r{} {}: {:6.1f} s left   ", p["id"].get<std::string>(),
                               p["phase"].get<std::string>(), p["remaining_seconds"].get<double>())
                << std::flush;
      bar_open = true;
    } else if (note->method == "operator.prompt") {
      end_bar();
      std::string deadline;
      if (p["deadline_seconds"].is_number()) {
        deadline = fmt::format(" (within {:.0f} s)", p["deadline_seconds"].get<double>());
      }
      fmt::print("PROMPT job {} {}: {}{}\n", p["id"].get<std::string>(), p["step"].get<std::string>(),
                 p["text"].get<std::string>(), deadline);
      if (p["step"] != "transfer") {
        fmt::print("  -> thermoformctl confirm {} {}\n", p["id"].get<std::string>(),
                   p["step"].get<std::string>());
      }
    } else if (note->method == "job.state") {
      end_bar();
      fmt::print("job {}: {}{}\n", p["id"].get<std::string>(), p["state"].get<std::string>(),
                 p["reason"].get<std::string>().empty() ? "" : " (" + p["reason"].get<std::string>() + ")");
    } else if (note->method == "machine.state" && p["faulted"].get<bool>() && id.empty()) {
      end_bar();
      fmt::print("machine FAULTED: {}\n", p["fault_reason"].get<std::string>());
    }
    if (note->method == "job.state" && !id.empty() && p["id"] == id) {
      const std::string state = p["state"];
      if (state == until) {
        return 0;
      }
      if (is_final(state)) {
        return state == "done" ? 0 : exit_job_failed;
      }
    }
  }
}

int list_ports(const Options& options)
{
  auto ports = thermoform::drivers::list_serial_ports();
  if (!ports) {
    std::cerr << "thermoformctl: " << ports.error().message << "\n";
    return exit_refused;
  }
  Json list = Json::array();
  for (const auto& p : *ports) {
    Json entry{{"path", p.path}, {"description", p.description}, {"transport", p.transport}};
    if (p.usb_vid && p.usb_pid) {
      entry["usb"] = fmt::format("{:04x}:{:04x}", *p.usb_vid, *p.usb_pid);
    }
    list.push_back(entry);
  }
  if (options.json) {
    std::cout << list.dump(2) << "\n";
  } else if (list.empty()) {
    std::cout << "no serial ports\n";
  } else {
    for (const auto& p : list) {
      fmt::print("{}  {} ({})\n", p["path"].get<std::string>(), p["description"].get<std::string>(),
                 p["transport"].get<std::string>());
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv)
{
  CLI::App app{"thermoformctl: operate the thermoforming machine through thermoformd"};
  app.set_version_flag("--version", fmt::format("thermoformctl {}", thermoform::protocol::version()));
  app.require_subcommand(1);
  Options options;
  const char* env_socket = std::getenv("THERMOFORM_SOCKET");
  options.socket = env_socket ? env_socket : "/run/thermoform/thermoformd.sock";
  app.add_option("--socket", options.socket, "thermoformd's socket (env THERMOFORM_SOCKET)")
      ->capture_default_str();
  app.add_flag("--json", options.json, "print the daemon's JSON answer (one object) for scripts");

  std::string id, step, file, until;
  auto* status = app.add_subcommand("status", "machine state, fault latch, inputs, prompt");
  auto* jobs = app.add_subcommand("jobs", "list jobs");
  auto* submit = app.add_subcommand("submit", "submit a job file (JSON, docs/jobs.md)");
  submit->add_option("FILE", file, "job file")->required();
  auto* show = app.add_subcommand("show", "one job with its outputs and history");
  show->add_option("ID", id)->required();
  auto* cancel = app.add_subcommand("cancel", "cancel a job (outputs safe if it is forming)");
  cancel->add_option("ID", id)->required();
  auto* form = app.add_subcommand("form", "start forming a planned job");
  form->add_option("ID", id)->required();
  bool acknowledge_warnings = false;
  form->add_flag("--acknowledge-warnings", acknowledge_warnings,
                 "form although the plan warns of webs, thin sheet or unvented pockets (see show)");
  auto* confirm = app.add_subcommand("confirm", "answer an operator prompt (sheet_loaded, removed)");
  confirm->add_option("ID", id)->required();
  confirm->add_option("STEP", step)->required();
  auto* estop = app.add_subcommand("estop", "software e-stop: outputs off, machine latched faulted");
  auto* reset = app.add_subcommand("reset", "clear the fault latch (only when the inputs are safe)");
  auto* watch_cmd =
      app.add_subcommand("watch", "follow jobs live: planning progress, heating countdown, prompts");
  watch_cmd->add_option("ID", id,
                        "only this job; exit when it ends (0 done, 4 failed/cancelled/interrupted)");
  watch_cmd->add_option("--until", until,
                        "with ID: also exit 0 when the job reaches this state (e.g. planned)");
  auto* profiles = app.add_subcommand("profiles", "the material and machine profiles a job may name");
  auto* ports = app.add_subcommand("ports", "list serial ports (for the clip sensor / Modbus RTU)");
  CLI11_PARSE(app, argc, argv);

  if (ports->parsed()) {
    return list_ports(options);
  }
  try {
    RpcClient client(options.socket);
    auto show_result = [&](const Json& result, const std::function<void()>& human) {
      if (options.json) {
        std::cout << result.dump(2) << "\n";
      } else {
        human();
      }
      return 0;
    };
    if (status->parsed()) {
      auto s = client.call("machine.status");
      return show_result(s, [&] { print_status(s); });
    }
    if (jobs->parsed()) {
      auto r = client.call("job.list");
      return show_result(r, [&] {
        for (const auto& j : r["jobs"]) {
          print_job_line(j);
        }
        if (r["jobs"].empty()) {
          std::cout << "no jobs\n";
        }
      });
    }
    if (profiles->parsed()) {
      auto r = client.call("profiles.list");
      return show_result(r, [&] { print_profiles(r); });
    }
    if (submit->parsed()) {
      Json job;
      try {
        job = thermoform::base::read_json_file(file);
      } catch (const thermoform::base::JsonError& e) {
        std::cerr << "thermoformctl: " << e.what() << "\n";
        return exit_usage;
      }
      const auto base = std::filesystem::absolute(file).parent_path().string();
      auto r = client.call("job.submit", {{"job", job}, {"base_dir", base}});
      return show_result(r, [&] { fmt::print("{}\n", r["id"].get<std::string>()); });
    }
    if (show->parsed()) {
      auto r = client.call("job.get", {{"id", id}});
      return show_result(r, [&] { print_job(r); });
    }
    if (cancel->parsed()) {
      auto r = client.call("job.cancel", {{"id", id}});
      return show_result(r, [&] { fmt::print("job {} cancelled\n", id); });
    }
    if (form->parsed()) {
      auto r = client.call("job.form", {{"id", id}, {"acknowledge_warnings", acknowledge_warnings}});
      return show_result(r, [&] {
        fmt::print("job {} forming: heat {:.0f} s, transfer within {:.0f} s, vacuum {:.0f} s\n", id,
                   r["heat_seconds"].get<double>(), r["transfer_limit_seconds"].get<double>(),
                   r["vacuum_hold_seconds"].get<double>());
      });
    }
    if (confirm->parsed()) {
      auto r = client.call("operator.confirm", {{"id", id}, {"step", step}});
      return show_result(r, [&] { fmt::print("job {}: {} confirmed\n", id, step); });
    }
    if (estop->parsed()) {
      auto r = client.call("machine.estop");
      return show_result(r,
                         [&] { fmt::print("machine stopped: {}\n", r["fault_reason"].get<std::string>()); });
    }
    if (reset->parsed()) {
      auto r = client.call("machine.reset");
      return show_result(r, [&] { std::cout << "fault latch cleared\n"; });
    }
    if (watch_cmd->parsed()) {
      return watch(client, options, id, until);
    }
  } catch (const ConnectionError& e) {
    std::cerr << "thermoformctl: " << e.what() << "\n";
    return exit_unreachable;
  } catch (const RpcError& e) {
    if (options.json) {
      std::cout << Json{{"error", {{"code", static_cast<int>(e.code())}, {"message", e.what()}}}}.dump(2)
                << "\n";
    }
    std::cerr << "thermoformctl: " << e.what() << "\n";
    return exit_refused;
  }
  return exit_usage;
}
