// The JSON-RPC methods of thermoformd: one table of name, summary, params and handler
// (docs/protocol.md lists the same methods; tests/daemon/method_table_test.cpp compares).
#include <fmt/format.h>

#include <algorithm>
#include <set>

#include "thermoform/daemon_core/daemon.hpp"

namespace thermoform::daemon_core {

using base::FieldSpec;
using base::JsonType;
using base::ObjectReader;
using protocol::ErrorCode;
using protocol::Json;
using protocol::RpcError;

const std::vector<Daemon::Method>& Daemon::methods()
{
  static const std::vector<Method> table = {
      {"server.info", "the daemon's name, version, backend, clock and methods", {}, &Daemon::on_server_info},
      {"machine.status", "the machine status object", {}, &Daemon::on_machine_status},
      {"machine.estop",
       "software e-stop: outputs off, fault latched, the forming job failed",
       {},
       &Daemon::on_machine_estop},
      {"machine.reset", "clears the fault latch if the inputs are safe", {}, &Daemon::on_machine_reset},
      {"job.submit",
       "validates a job, resolves its paths against base_dir and queues its planning",
       {{"job", JsonType::any, true}, {"base_dir", JsonType::string, false}},
       &Daemon::on_job_submit},
      {"job.list",
       "the job records, oldest first, optionally of one state",
       {{"state", JsonType::string, false}},
       &Daemon::on_job_list},
      {"job.get",
       "one job record with its state history",
       {{"id", JsonType::string, true}},
       &Daemon::on_job_get},
      {"job.cancel",
       "cancels a job that has not finished; while forming the outputs go safe",
       {{"id", JsonType::string, true}},
       &Daemon::on_job_cancel},
      {"job.form",
       "starts forming a planned job after the preflight",
       {{"id", JsonType::string, true}, {"acknowledge_warnings", JsonType::boolean, false}},
       &Daemon::on_job_form},
      {"operator.confirm",
       "the operator confirms a step of the forming job",
       {{"id", JsonType::string, true}, {"step", JsonType::string, true}},
       &Daemon::on_operator_confirm},
      {"profiles.list",
       "the material and machine profiles a job may name, with their recipe and sizes",
       {},
       &Daemon::on_profiles_list},
      {"events.subscribe",
       "this connection receives the notifications of these topics (and job)",
       {{"topics", JsonType::string_array, false}, {"job", JsonType::string, false}},
       &Daemon::on_events_subscribe},
  };
  return table;
}

Json Daemon::handle(ClientSession& session, const protocol::Request& request)
{
  try {
    ObjectReader params(request.params, "", "params");
    const auto& table = methods();
    const auto method =
        std::find_if(table.begin(), table.end(), [&](const Method& m) { return m.name == request.method; });
    if (method == table.end()) {
      throw RpcError(ErrorCode::method_not_found, fmt::format("unknown method \"{}\"", request.method));
    }
    params.check(method->params);
    return (this->*method->handler)(session, params);
  } catch (const base::JsonError& e) {
    // Only the params reader's errors are the client's; any other (a profile, a file) is not.
    if (!e.source().empty() || !(e.field() == "params" || e.field().starts_with("params."))) {
      throw;
    }
    throw protocol::to_rpc_error(e, ErrorCode::invalid_params);
  }
}

Json Daemon::on_server_info(ClientSession& /*session*/, ObjectReader& /*params*/)
{
  return server_info();
}

Json Daemon::on_machine_status(ClientSession& /*session*/, ObjectReader& /*params*/)
{
  return machine_status();
}

// The machine commands are answered from the machine thread: the handler queues them and defers its
// reply, which the event loop sends once the machine has acted and published its snapshot.

Json Daemon::on_machine_estop(ClientSession& session, ObjectReader& /*params*/)
{
  machine_.estop("e-stop requested by an operator", [this, reply = session.defer()](FormingController&) {
    machine_.then_on_loop([this, reply] { reply.result(machine_status()); });
  });
  return nullptr;
}

Json Daemon::on_machine_reset(ClientSession& session, ObjectReader& /*params*/)
{
  machine_.submit([this, reply = session.defer()](FormingController& controller) {
    auto why = controller.reset();
    machine_.then_on_loop([this, reply, why] {
      if (why) {
        reply.error(RpcError(ErrorCode::unsafe_inputs, "reset refused: " + *why));
      } else {
        reply.result(machine_status());
      }
    });
  });
  return nullptr;
}

Json Daemon::on_job_submit(ClientSession& /*session*/, ObjectReader& params)
{
  const Json& job = params.value("job");
  const auto base_dir = params.string_or("base_dir", "/");
  if (!std::filesystem::path(base_dir).is_absolute()) {
    params.fail("base_dir", "must be an absolute path");
  }
  return job_json(submit(validate_job(job, base_dir)), false);
}

Json Daemon::on_job_list(ClientSession& /*session*/, ObjectReader& params)
{
  const auto filter = params.optional_string("state");
  if (filter && !base::from_name<JobState>(*filter)) {
    params.fail("state", fmt::format("\"{}\" is not a job state", *filter));
  }
  Json jobs = Json::array();
  for (const auto& job : store_->list()) {
    if (!filter || *filter == base::name_of(job.state)) {
      jobs.push_back(job_json(job, false));
    }
  }
  return Json{{"jobs", jobs}};
}

Json Daemon::on_job_get(ClientSession& /*session*/, ObjectReader& params)
{
  const auto id = params.string("id");
  auto job = store_->get(id);
  if (!job) {
    throw RpcError(ErrorCode::job_not_found, fmt::format("no job {}", id));
  }
  return job_json(*job, true);
}

Json Daemon::on_job_cancel(ClientSession& session, ObjectReader& params)
{
  return job_cancel(session, params.string("id"));
}

Json Daemon::on_job_form(ClientSession& session, ObjectReader& params)
{
  const auto id = params.string("id");
  return job_form(session, id, params.boolean_or("acknowledge_warnings", false));
}

Json Daemon::on_operator_confirm(ClientSession& session, ObjectReader& params)
{
  const auto id = params.string("id");
  const auto step = params.string("step");
  if (!store_->get(id)) {
    throw RpcError(ErrorCode::job_not_found, fmt::format("no job {}", id));
  }
  machine_.submit([this, reply = session.defer(), id, step](FormingController& controller) {
    auto why = controller.confirm(id, step);
    const bool faulted = controller.faulted();
    machine_.then_on_loop([reply, id, step, why, faulted] {
      if (why) {
        reply.error(RpcError(faulted ? ErrorCode::machine_faulted : ErrorCode::invalid_state, *why));
      } else {
        reply.result(Json{{"id", id}, {"step", step}, {"accepted", true}});
      }
    });
  });
  return nullptr;
}

Json Daemon::on_events_subscribe(ClientSession& session, ObjectReader& params)
{
  std::set<std::string> topics{"job", "machine", "prompt"};
  if (auto chosen = params.optional_strings("topics")) {
    topics.clear();
    for (std::size_t i = 0; i < chosen->size(); ++i) {
      const std::string& topic = (*chosen)[i];
      if (topic != "job" && topic != "machine" && topic != "prompt") {
        params.fail(fmt::format("topics[{}]", i),
                    fmt::format("\"{}\" is not one of job, machine, prompt", topic));
      }
      topics.insert(topic);
    }
  }
  session.topics = topics;
  session.job_filter = params.optional_string("job");
  return Json{{"topics", topics}, {"job", session.job_filter ? Json(*session.job_filter) : Json(nullptr)}};
}

Json Daemon::on_profiles_list(ClientSession& /*session*/, ObjectReader& /*params*/)
{
  const auto catalog = planner_.profiles();
  Json materials = Json::array();
  for (const auto& m : catalog.materials) {
    materials.push_back({{"name", m.name},
                         {"thickness_mm", m.thickness_mm},
                         {"heat_seconds", m.recipe.heat_seconds},
                         {"transfer_limit_seconds", m.recipe.transfer_limit_seconds},
                         {"vacuum_hold_seconds", m.recipe.vacuum_hold_seconds},
                         {"content_hash", m.content_hash}});
  }
  Json machines = Json::array();
  for (const auto& m : catalog.machines) {
    machines.push_back({{"name", m.name},
                        {"working_area_x_mm", m.working_area_x_mm},
                        {"working_area_y_mm", m.working_area_y_mm},
                        {"sheet_x_mm", m.sheet_x_mm},
                        {"sheet_y_mm", m.sheet_y_mm},
                        {"max_draw_depth_mm", m.max_draw_depth_mm}});
  }
  Json problems = Json::array();
  for (const auto& p : catalog.problems) {
    problems.push_back({{"file", p.file}, {"message", p.message}});
  }
  return Json{{"materials", materials}, {"machines", machines}, {"problems", problems}};
}

}  // namespace thermoform::daemon_core
