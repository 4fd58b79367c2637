#pragma once
// thermoformd's core: the job service behind the socket. The event loop (one injected io_context)
// runs the RPC server and the store; the machine loop (scan, sequencer, supervisor, outputs) runs on
// its own thread, and planning on a third.

#include <asio/io_context.hpp>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "thermoform/base/clock.hpp"
#include "thermoform/base/strict_json.hpp"
#include "thermoform/daemon_core/config.hpp"
#include "thermoform/daemon_core/forming.hpp"
#include "thermoform/daemon_core/job_store.hpp"
#include "thermoform/daemon_core/machine_loop.hpp"
#include "thermoform/daemon_core/machine_port.hpp"
#include "thermoform/daemon_core/rpc_server.hpp"

namespace thermoform::daemon_core {

/// The material facts forming must match.
struct MaterialInfo {
  std::string content_hash;
  HeatRecipe recipe;
};

/// What planning produced (paths are absolute).
struct PlanOutcome {
  std::string material_hash;                          ///< hash of the material profile the plan used
  nlohmann::json outputs = nlohmann::json::object();  ///< pattern_pdf, vented_model, report, ...
  nlohmann::json findings = nlohmann::json::array();  ///< formability findings: kind, severity, message
};

/// A material profile the daemon can load, with the numbers an operator chooses it by.
struct MaterialSummary {
  std::string name;          ///< what a job's "material" says: the file's stem
  double thickness_mm = 0;   ///< the sheet's thickness h0
  HeatRecipe recipe;         ///< heat, transfer limit and vacuum hold in seconds
  std::string content_hash;  ///< the hash a plan records (job.form compares it)
};

/// A machine profile the daemon can load, with its sizes in mm.
struct MachineSummary {
  std::string name;  ///< what a job's "machine" says: the file's stem
  double working_area_x_mm = 0;
  double working_area_y_mm = 0;
  double sheet_x_mm = 0;
  double sheet_y_mm = 0;
  double max_draw_depth_mm = 0;
};

/// A profile file that does not load: the file and the loader's one-line message.
struct ProfileProblem {
  std::string file;
  std::string message;
};

/// Every profile in the profiles directory, sorted by name; the ones that fail to load in `problems`.
struct ProfileCatalog {
  std::vector<MaterialSummary> materials;
  std::vector<MachineSummary> machines;
  std::vector<ProfileProblem> problems;
};

/// Resolves profiles and runs plans; the daemon's seam to thermoform::sim.
class PlanningBackend {
 public:
  virtual ~PlanningBackend() = default;
  /// The material profile `name` as it is now. Throws std::exception with a one-line message.
  [[nodiscard]] virtual MaterialInfo material(const std::string& name) = 0;
  /// The material and machine profiles a job may name, as they are on disk now. Never throws for a
  /// profile that does not load: it is listed in `problems`.
  [[nodiscard]] virtual ProfileCatalog profiles() = 0;
  /// Checks what can be checked before planning (plan options, machine profile). Throws
  /// std::exception with a one-line message naming the field.
  virtual void check_plan_options(const JobRecord& /*job*/) {}
  /// Plans `job` into out_dir (runs on a worker thread). progress(fraction in [0,1], message) may be
  /// called from that thread; stop when `cancel` becomes true. Throws std::exception on failure.
  [[nodiscard]] virtual PlanOutcome plan(const JobRecord& job, const std::filesystem::path& out_dir,
                                         const std::function<void(double, const std::string&)>& progress,
                                         const std::atomic<bool>& cancel) = 0;
};

class Daemon {
 public:
  /// One JSON-RPC method (Moonraker's register_endpoint, Kea's command manager): its params are
  /// checked against `params` before `handler` runs, which reads them through the same reader.
  struct Method {
    std::string_view name;
    std::string_view summary;             ///< one line, listed by server.info
    std::vector<base::FieldSpec> params;  ///< every other key is invalid_params
    protocol::Json (Daemon::*handler)(ClientSession& session, base::ObjectReader& params);
  };
  /// Every method the daemon answers, in the order docs/protocol.md lists them (a test compares).
  [[nodiscard]] static const std::vector<Method>& methods();

  /// Throws std::runtime_error when the clock is accelerated on a real (non-simulated) machine.
  Daemon(asio::io_context& io, DaemonConfig config, MachinePort& port, const base::Clock& clock,
         PlanningBackend& planner);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// Drives outputs safe, recovers the store, listens, starts the machine thread and planning.
  /// Throws std::runtime_error (socket, store) with a one-line message.
  void start();
  /// Machine thread joined, the forming job failed with `reason`, outputs safe and in the audit log,
  /// socket closed, worker joined. Event loop only. Idempotent.
  void stop(const std::string& reason = "daemon shutting down");

  /// Answers one request through methods() (exposed for in-process tests). Throws protocol::RpcError:
  /// method_not_found for a name not in the table, invalid_params naming the field.
  protocol::Json handle(ClientSession& session, const protocol::Request& request);

  /// The machine thread: its snapshot, its scan timing, and submit() for commands.
  [[nodiscard]] MachineLoop& machine() noexcept { return machine_; }
  [[nodiscard]] JobStore& store() noexcept { return *store_; }
  [[nodiscard]] RpcServer& server() noexcept { return server_; }
  /// Submits a validated job (spool and job.submit). Returns the new job's record once it is committed
  /// to the store. `spool_file`: see JobStore::create. Throws StoreError when the store cannot take it.
  JobRecord submit(const protocol::JobSpec& resolved_spec, const std::string& spool_file = "");
  /// Checks and resolves a job object against base_dir and the allowed roots, and that its
  /// material exists. Throws protocol::RpcError(invalid_job).
  [[nodiscard]] protocol::JobSpec validate_job(const nlohmann::json& job,
                                               const std::filesystem::path& base_dir);

 private:
  // The handlers of methods(), in daemon_methods.cpp.
  protocol::Json on_server_info(ClientSession& session, base::ObjectReader& params);
  protocol::Json on_machine_status(ClientSession& session, base::ObjectReader& params);
  protocol::Json on_machine_estop(ClientSession& session, base::ObjectReader& params);
  protocol::Json on_machine_reset(ClientSession& session, base::ObjectReader& params);
  protocol::Json on_job_submit(ClientSession& session, base::ObjectReader& params);
  protocol::Json on_job_list(ClientSession& session, base::ObjectReader& params);
  protocol::Json on_job_get(ClientSession& session, base::ObjectReader& params);
  protocol::Json on_job_cancel(ClientSession& session, base::ObjectReader& params);
  protocol::Json on_job_form(ClientSession& session, base::ObjectReader& params);
  protocol::Json on_operator_confirm(ClientSession& session, base::ObjectReader& params);
  protocol::Json on_events_subscribe(ClientSession& session, base::ObjectReader& params);
  protocol::Json on_profiles_list(ClientSession& session, base::ObjectReader& params);

  protocol::Json server_info() const;
  protocol::Json machine_status() const;
  protocol::Json job_json(const JobRecord& job, bool with_history) const;
  protocol::Json job_form(ClientSession& session, const std::string& id, bool acknowledge_warnings);
  protocol::Json prompt_json(const MachinePrompt& prompt) const;
  protocol::Json job_cancel(ClientSession& session, const std::string& id);
  void set_job_state(const std::string& id, JobState state, const std::string& reason = "");
  void after_scan(FormingController& controller);
  void notify_machine();
  void enqueue_plan(const std::string& id);
  void planning_loop();
  FormingEvents forming_events();
  /// Machine thread -> event loop, in order (thread-safe).
  void post_to_loop(std::function<void()> fn);
  /// Runs what the machine thread handed over (event loop, and stop() after the join).
  void drain_outbox();

  /// Closures from the machine thread waiting for the event loop. Shared with the posted drain so a
  /// drain that runs after the daemon is gone finds it closed.
  struct Outbox {
    std::mutex mutex;
    std::vector<std::function<void()>> pending;
    bool drain_posted = false;
    bool closed = false;
  };

  asio::io_context& io_;
  DaemonConfig config_;
  const base::Clock& clock_;
  PlanningBackend& planner_;
  std::string backend_;  ///< port.describe(), read once: the port belongs to the machine thread
  bool simulated_;
  std::unique_ptr<JobStore> store_;
  std::shared_ptr<Outbox> outbox_ = std::make_shared<Outbox>();
  int last_remaining_whole_seconds_ = -1;  ///< machine thread only
  std::string machine_job_;                ///< machine thread only: the job the outputs serve
  MachineLoop machine_;
  RpcServer server_;
  bool running_ = false;

  // Planning worker: the queue is shared with the worker thread under mutex_.
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::string> plan_queue_;
  std::string planning_job_;
  std::atomic<bool> cancel_plan_{false};
  bool stopping_ = false;
  std::thread worker_;
};

}  // namespace thermoform::daemon_core
