#include "thermoform/daemon_core/daemon.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <asio/post.hpp>
#include <cmath>
#include <cstring>
#include <future>
#include <string_view>

#include "thermoform/daemon_core/version.hpp"

namespace thermoform::daemon_core {

using protocol::ErrorCode;
using protocol::Json;
using protocol::RpcError;

namespace {
std::int64_t unix_ms_now()
{
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

/// The plan's warnings a forming spends a sheet on (docs/formability.md): job.form needs them
/// acknowledged. Other warnings (draft, colour) do not stop a forming.
Json sheet_wasting_findings(const Json& findings)
{
  static constexpr std::array<std::string_view, 3> kinds = {"web", "thin_sheet", "unvented_pocket"};
  Json out = Json::array();
  for (const Json& f : findings) {
    const std::string kind = f.value("kind", "");
    if (f.value("severity", "") == "warning" && std::find(kinds.begin(), kinds.end(), kind) != kinds.end()) {
      out.push_back(f);
    }
  }
  return out;
}
}  // namespace

Daemon::Daemon(asio::io_context& io, DaemonConfig config, MachinePort& port, const base::Clock& clock,
               PlanningBackend& planner)
    : io_(io),
      config_(std::move(config)),
      clock_(clock),
      planner_(planner),
      backend_(port.describe()),
      simulated_(port.is_simulated()),
      machine_(
          port, clock_, config_.clip, forming_events(), config_.prompt_timeout_seconds,
          config_.scan_period_ms, [this](std::function<void()> fn) { post_to_loop(std::move(fn)); },
          [this](FormingController& controller) { after_scan(controller); }),
      server_(io_, config_.socket,
              [this](ClientSession& s, const protocol::Request& r) { return handle(s, r); })
{
  if (clock_.scale() != 1.0 && !simulated_) {
    throw std::runtime_error(fmt::format(
        "time_scale {}: an accelerated clock is allowed only on a simulated backend; {} runs in real time",
        clock_.scale(), backend_));
  }
}

Daemon::~Daemon()
{
  stop();
  std::lock_guard lock(outbox_->mutex);
  outbox_->closed = true;
  outbox_->pending.clear();
}

void Daemon::post_to_loop(std::function<void()> fn)
{
  bool post = false;
  {
    std::lock_guard lock(outbox_->mutex);
    if (outbox_->closed) {
      return;
    }
    outbox_->pending.push_back(std::move(fn));
    post = !outbox_->drain_posted;
    outbox_->drain_posted = true;
  }
  if (post) {
    asio::post(io_, [this, outbox = outbox_] {
      {
        std::lock_guard lock(outbox->mutex);
        if (outbox->closed) {
          return;
        }
      }
      drain_outbox();
    });
  }
}

void Daemon::drain_outbox()
{
  std::vector<std::function<void()>> pending;
  {
    std::lock_guard lock(outbox_->mutex);
    pending.swap(outbox_->pending);
    outbox_->drain_posted = false;
  }
  for (const auto& fn : pending) {
    try {
      fn();
    } catch (const std::exception& e) {
      spdlog::error("handling a machine event: {}", e.what());
    }
  }
}

// The events run on the machine thread: they only stage work for the event loop, which logs, writes
// SQLite and notifies (none of that may hold up a scan).
FormingEvents Daemon::forming_events()
{
  FormingEvents e;
  e.output_changed = [this](const std::string& output, bool on, base::TimePoint at) {
    machine_.then_on_loop([this, output, on, at, job = machine_job_, unix_ms = unix_ms_now()] {
      spdlog::info("{} {}{}", output, on ? "on" : "off", job.empty() ? "" : fmt::format(" (job {})", job));
      if (store_) {
        try {
          store_->audit({at.time_since_epoch().count(), unix_ms, output, on, job});
        } catch (const std::exception& ex) {
          spdlog::error("audit log: {}", ex.what());
        }
      }
      notify_machine();
    });
  };
  e.step_changed = [this](const std::string& job, FormingStep step) {
    machine_job_ = step == FormingStep::idle ? std::string() : job;
    last_remaining_whole_seconds_ = -1;
    machine_.then_on_loop([this] { notify_machine(); });
  };
  e.prompt = [this](const std::string& job, const std::string& step, const std::string& text,
                    std::optional<base::TimePoint> deadline) {
    machine_.then_on_loop([this, prompt = MachinePrompt{job, step, text, deadline}] {
      spdlog::info("job {}: operator prompt {}: {}", prompt.job_id, prompt.step, prompt.text);
      server_.notify("prompt", "operator.prompt", prompt_json(prompt), prompt.job_id);
    });
  };
  e.finished = [this](const std::string& job, FormingEnd end, const std::string& reason) {
    const JobState state = end == FormingEnd::done
                               ? JobState::done
                               : (end == FormingEnd::cancelled ? JobState::cancelled : JobState::failed);
    machine_.then_on_loop([this, job, state, reason] { set_job_state(job, state, reason); });
  };
  e.latch_changed = [this](bool faulted, const std::string& reason) {
    machine_.then_on_loop([this, faulted, reason] {
      if (faulted) {
        spdlog::error("machine faulted: {}", reason);
      } else {
        spdlog::info("fault latch cleared");
      }
      notify_machine();
    });
  };
  return e;
}

void Daemon::after_scan(FormingController& controller)
{
  if (auto remaining = controller.remaining_seconds()) {
    const int whole = static_cast<int>(std::ceil(*remaining));
    if (whole != last_remaining_whole_seconds_) {
      last_remaining_whole_seconds_ = whole;
      machine_.then_on_loop([this, job = controller.job_id(), step = controller.step(), r = *remaining] {
        server_.notify("job", "job.progress",
                       Json{{"id", job}, {"phase", base::name_of(step)}, {"remaining_seconds", r}}, job);
      });
    }
  }
}

void Daemon::start()
{
  // The store opens first only so the audit log records the start-up "all off"; the first
  // device contact is that all-off, followed at once by scanning (which feeds the device watchdog).
  std::filesystem::create_directories(config_.state_dir);
  store_ = std::make_unique<JobStore>(config_.state_dir / "jobs.db");
  machine_.start();
  try {
    const auto recovery = store_->recover();
    for (const auto& id : recovery.interrupted) {
      spdlog::warn("job {} was forming when the daemon stopped: interrupted, discard its sheet", id);
    }
    server_.listen();
    running_ = true;
    worker_ = std::thread([this] { planning_loop(); });
    for (const auto& id : recovery.requeued) {
      enqueue_plan(id);
    }
  } catch (...) {
    machine_.stop("daemon start-up failed");
    throw;
  }
  spdlog::info("listening on {} ({}, time scale {}, machine thread scanning every {} ms)",
               config_.socket.path.string(), backend_, clock_.scale(), config_.scan_period_ms);
}

void Daemon::stop(const std::string& reason)
{
  if (!running_) {
    return;
  }
  // The machine first: once its thread is joined the outputs are off, and what it handed over
  // (the audit records of that, the job failed) is written before the socket closes.
  machine_.stop(reason);
  drain_outbox();
  running_ = false;
  server_.stop();
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    cancel_plan_ = true;
  }
  wake_.notify_all();
  if (worker_.joinable()) {
    worker_.join();
  }
}

void Daemon::notify_machine()
{
  if (running_) {
    server_.notify("machine", "machine.state", machine_status());
  }
}

void Daemon::set_job_state(const std::string& id, JobState state, const std::string& reason)
{
  store_->set_state(id, state, reason);
  if (!reason.empty()) {
    spdlog::info("job {}: {} ({})", id, base::name_of(state), reason);
  } else {
    spdlog::info("job {}: {}", id, base::name_of(state));
  }
  server_.notify("job", "job.state", Json{{"id", id}, {"state", base::name_of(state)}, {"reason", reason}},
                 id);
}

namespace {

/// server.info's list of methods(): name, summary and each param's name, type and presence.
Json method_list()
{
  Json methods = Json::array();
  for (const auto& method : Daemon::methods()) {
    Json params = Json::array();
    for (const auto& param : method.params) {
      params.push_back(
          Json{{"name", param.name}, {"type", base::name_of(param.type)}, {"required", param.required}});
    }
    methods.push_back(Json{{"name", method.name}, {"summary", method.summary}, {"params", params}});
  }
  return methods;
}

}  // namespace

Json Daemon::server_info() const
{
  return Json{{"name", "thermoformd"},
              {"version", std::string(version())},
              {"banner", version_banner()},
              {"backend", backend_},
              {"simulated", simulated_},
              {"time_scale", clock_.scale()},
              {"scan_period_ms", config_.scan_period_ms},
              {"socket", config_.socket.path.string()},
              {"pid", static_cast<std::int64_t>(::getpid())},
              {"methods", method_list()}};
}

Json Daemon::prompt_json(const MachinePrompt& prompt) const
{
  Json out{
      {"id", prompt.job_id}, {"step", prompt.step}, {"text", prompt.text}, {"deadline_seconds", nullptr}};
  if (prompt.deadline) {
    const double seconds = base::to_seconds(*prompt.deadline - clock_.now());
    out["deadline_seconds"] = seconds;
    out["deadline_unix_ms"] = unix_ms_now() + static_cast<std::int64_t>(seconds * 1000.0 / clock_.scale());
  }
  return out;
}

Json Daemon::machine_status() const
{
  const auto snapshot = machine_.snapshot();
  const auto& in = snapshot->inputs;
  Json status{{"faulted", snapshot->faulted},
              {"fault_reason", snapshot->fault_reason},
              {"step", base::name_of(snapshot->step)},
              {"job", snapshot->job_id.empty() ? Json(nullptr) : Json(snapshot->job_id)},
              {"heater", snapshot->heater_commanded},
              {"pump", snapshot->pump_commanded},
              {"heater_cap_seconds", snapshot->heater_cap_seconds},
              {"inputs",
               {{"connected", in.connected},
                {"clip_height_mm", in.clip_height_mm},
                {"container_present", in.container_present},
                {"estop_pressed", in.estop_pressed},
                {"heater_on", in.heater_on},
                {"pump_on", in.pump_on},
                {"error", in.error}}},
              {"prompt", snapshot->prompt ? prompt_json(*snapshot->prompt) : Json(nullptr)}};
  if (in.sheet_temperature_c) {
    // Only a device with the input reports it: an absent key, never a made-up value.
    status["inputs"]["sheet_temperature_c"] = *in.sheet_temperature_c;
  }
  if (snapshot->timed_step_end) {
    status["remaining_seconds"] = std::max(0.0, base::to_seconds(*snapshot->timed_step_end - clock_.now()));
  } else {
    status["remaining_seconds"] = nullptr;
  }
  return status;
}

Json Daemon::job_json(const JobRecord& job, bool with_history) const
{
  Json out{{"id", job.id},
           {"state", base::name_of(job.state)},
           {"reason", job.reason},
           {"job", protocol::to_json(job.spec)},
           {"progress", job.progress},
           {"material_hash", job.material_hash},
           {"plan_dir", job.plan_dir},
           {"outputs", job.plan_result},
           {"findings", job.findings},
           {"heater_on_seconds", store_->heater_on_seconds(job.id)},
           {"created_unix_ms", job.created_unix_ms},
           {"updated_unix_ms", job.updated_unix_ms}};
  if (with_history) {
    Json history = Json::array();
    for (const auto& h : store_->history(job.id)) {
      history.push_back(
          Json{{"state", base::name_of(h.state)}, {"reason", h.reason}, {"unix_ms", h.unix_ms}});
    }
    out["history"] = history;
  }
  return out;
}

protocol::JobSpec Daemon::validate_job(const nlohmann::json& job, const std::filesystem::path& base_dir)
{
  auto spec = protocol::resolve_job_paths(protocol::parse_job_spec(job), base_dir, config_.allowed_roots);
  for (const auto& [field, path] : {std::pair{"model", spec.model}, std::pair{"texture", spec.texture},
                                    std::pair{"vents_file", spec.vents_file}}) {
    if (!path.empty() && !std::filesystem::is_regular_file(path)) {
      throw RpcError(ErrorCode::invalid_job, fmt::format("job.{}: {}: no such file", field, path),
                     Json{{"field", field}});
    }
  }
  try {
    (void)planner_.material(spec.material);
  } catch (const std::exception& e) {
    throw RpcError(ErrorCode::invalid_job, fmt::format("job.material: {}", e.what()),
                   Json{{"field", "material"}});
  }
  try {
    JobRecord probe;
    probe.spec = spec;
    planner_.check_plan_options(probe);
  } catch (const std::exception& e) {
    throw RpcError(ErrorCode::invalid_job, e.what());
  }
  return spec;
}

JobRecord Daemon::submit(const protocol::JobSpec& resolved_spec, const std::string& spool_file)
{
  auto record = store_->create(resolved_spec, spool_file);
  spdlog::info("job {} submitted ({})", record.id, resolved_spec.model);
  server_.notify("job", "job.state", Json{{"id", record.id}, {"state", "submitted"}, {"reason", ""}},
                 record.id);
  enqueue_plan(record.id);
  return record;
}

void Daemon::enqueue_plan(const std::string& id)
{
  {
    std::lock_guard lock(mutex_);
    plan_queue_.push_back(id);
  }
  wake_.notify_one();
}

void Daemon::planning_loop()
{
  if (config_.planning_nice) {
    // Raising the nice value needs no privilege; a filtered setpriority leaves planning where it was.
    if (::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), *config_.planning_nice) != 0) {
      spdlog::warn("planning_nice {}: setpriority: {}; planning runs at the daemon's priority",
                   *config_.planning_nice, std::strerror(errno));
    }
  }
  for (;;) {
    std::string id;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return stopping_ || !plan_queue_.empty(); });
      if (stopping_) {
        return;
      }
      id = plan_queue_.front();
      plan_queue_.pop_front();
      planning_job_ = id;
      cancel_plan_ = false;
    }
    // The store belongs to the event loop: read and write it there, and wait for the answer.
    auto fetched = std::make_shared<std::promise<std::optional<JobRecord>>>();
    auto future = fetched->get_future();
    asio::post(io_, [this, id, fetched] {
      auto job = store_->get(id);
      if (job && job->state == JobState::submitted) {
        set_job_state(id, JobState::planning);
        fetched->set_value(job);
      } else {
        fetched->set_value(std::nullopt);
      }
    });
    while (future.wait_for(std::chrono::milliseconds(50)) != std::future_status::ready) {
      std::lock_guard lock(mutex_);
      if (stopping_) {
        return;  // the event loop may no longer run to answer
      }
    }
    auto job = future.get();
    if (!job) {
      continue;
    }
    const std::filesystem::path out_dir =
        job->spec.output_dir.empty() ? config_.output_dir / id : std::filesystem::path(job->spec.output_dir);
    auto last_report = std::chrono::steady_clock::now() - std::chrono::seconds(1);
    auto progress = [&](double fraction, const std::string& message) {
      const auto now = std::chrono::steady_clock::now();
      if (now - last_report < std::chrono::milliseconds(100) && fraction < 1.0) {
        return;
      }
      last_report = now;
      asio::post(io_, [this, id, fraction, message] {
        store_->set_progress(id, fraction);
        server_.notify("job", "job.progress",
                       Json{{"id", id}, {"phase", "planning"}, {"fraction", fraction}, {"message", message}},
                       id);
      });
    };
    try {
      PlanOutcome outcome = planner_.plan(*job, out_dir, progress, cancel_plan_);
      asio::post(io_, [this, id, outcome, out_dir] {
        auto current = store_->get(id);
        if (current && current->state == JobState::planning) {
          store_->set_plan(id, outcome.material_hash, out_dir.string(), outcome.outputs, outcome.findings);
          set_job_state(id, JobState::planned);
        }
      });
    } catch (const std::exception& e) {
      const std::string why = e.what();
      asio::post(io_, [this, id, why] {
        auto current = store_->get(id);
        if (current && current->state == JobState::planning) {
          set_job_state(id, JobState::failed, "planning: " + why);
        }
      });
    }
    std::lock_guard lock(mutex_);
    planning_job_.clear();
  }
}

Json Daemon::job_form(ClientSession& session, const std::string& id, bool acknowledge_warnings)
{
  auto job = store_->get(id);
  if (!job) {
    throw RpcError(ErrorCode::job_not_found, fmt::format("no job {}", id));
  }
  if (job->state != JobState::planned) {
    throw RpcError(ErrorCode::invalid_state, fmt::format("job {} is {}: only a planned job can be formed", id,
                                                         base::name_of(job->state)));
  }
  if (!acknowledge_warnings) {
    const Json wasteful = sheet_wasting_findings(job->findings);
    if (!wasteful.empty()) {
      throw RpcError(ErrorCode::unacknowledged_findings,
                     fmt::format("job {}: the plan warns of {} finding(s) that waste a sheet, first: {}; "
                                 "form with acknowledge_warnings to go ahead",
                                 id, wasteful.size(), wasteful.front().value("message", "")),
                     Json{{"findings", wasteful}});
    }
  }
  MaterialInfo material;
  try {
    material = planner_.material(job->spec.material);
  } catch (const std::exception& e) {
    throw RpcError(ErrorCode::profile_mismatch, fmt::format("material {}: {}", job->spec.material, e.what()));
  }
  if (material.content_hash != job->material_hash) {
    throw RpcError(
        ErrorCode::profile_mismatch,
        fmt::format("material {} changed since job {} was planned (plan used {}, the profile is now {}): "
                    "the pattern was computed for other parameters; submit the job again",
                    job->spec.material, id, job->material_hash, material.content_hash));
  }
  const auto snapshot = machine_.snapshot();
  if (snapshot->faulted) {
    throw RpcError(ErrorCode::machine_faulted,
                   fmt::format("machine is faulted ({}): machine.reset first", snapshot->fault_reason));
  }
  if (snapshot->step != FormingStep::idle) {
    throw RpcError(ErrorCode::machine_busy, fmt::format("machine is busy forming job {}", snapshot->job_id));
  }
  // Forming in the store before the machine starts it, so a second job.form of it is refused here.
  set_job_state(id, JobState::forming);
  const HeatRecipe recipe = material.recipe;
  machine_.submit([this, reply = session.defer(), id, recipe](FormingController& controller) {
    // The snapshot may be a scan old: the machine thread decides.
    std::optional<RpcError> refused;
    if (controller.faulted()) {
      refused =
          RpcError(ErrorCode::machine_faulted,
                   fmt::format("machine is faulted ({}): machine.reset first", controller.fault_reason()));
    } else if (controller.step() != FormingStep::idle) {
      refused = RpcError(ErrorCode::machine_busy,
                         fmt::format("machine is busy forming job {}", controller.job_id()));
    } else if (auto why = controller.start(id, recipe)) {
      refused = RpcError(ErrorCode::invalid_state, *why);
    }
    machine_.then_on_loop([this, reply, id, recipe, refused] {
      if (refused) {
        set_job_state(id, JobState::planned, fmt::format("forming refused: {}", refused->what()));
        reply.error(*refused);
        return;
      }
      reply.result(Json{{"id", id},
                        {"state", "forming"},
                        {"heat_seconds", recipe.heat_seconds},
                        {"transfer_limit_seconds", recipe.transfer_limit_seconds},
                        {"vacuum_hold_seconds", recipe.vacuum_hold_seconds}});
    });
  });
  return nullptr;
}

Json Daemon::job_cancel(ClientSession& session, const std::string& id)
{
  auto job = store_->get(id);
  if (!job) {
    throw RpcError(ErrorCode::job_not_found, fmt::format("no job {}", id));
  }
  if (is_final(job->state)) {
    throw RpcError(ErrorCode::invalid_state,
                   fmt::format("job {} is already {}", id, base::name_of(job->state)));
  }
  if (job->state == JobState::forming) {
    machine_.submit([this, reply = session.defer(), id](FormingController& controller) {
      auto why = controller.cancel(id);
      machine_.then_on_loop([reply, id, why] {
        if (why) {
          reply.error(RpcError(ErrorCode::invalid_state, *why));
        } else {
          reply.result(Json{{"id", id}, {"state", "cancelled"}});
        }
      });
    });
    return nullptr;
  }
  {
    std::lock_guard lock(mutex_);
    if (planning_job_ == id) {
      cancel_plan_ = true;
    }
    std::erase(plan_queue_, id);
  }
  set_job_state(id, JobState::cancelled, "cancelled by the operator");
  return Json{{"id", id}, {"state", "cancelled"}};
}

}  // namespace thermoform::daemon_core
