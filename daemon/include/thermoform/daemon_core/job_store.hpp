#pragma once
// Jobs, their state history and the audit log of every output change, in SQLite (WAL).

#include <array>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "thermoform/base/enum_names.hpp"
#include "thermoform/protocol/job_spec.hpp"

struct sqlite3;

namespace thermoform::daemon_core {

/// Job lifecycle: submitted -> planning -> planned -> forming -> done | failed | cancelled | interrupted.
enum class JobState { submitted, planning, planned, forming, done, failed, cancelled, interrupted };
/// The state names of the protocol and the jobs table (base::name_of, base::from_name).
constexpr std::array<base::EnumName<JobState>, 8> enum_names(JobState)
{
  using enum JobState;
  return {{{submitted, "submitted"},
           {planning, "planning"},
           {planned, "planned"},
           {forming, "forming"},
           {done, "done"},
           {failed, "failed"},
           {cancelled, "cancelled"},
           {interrupted, "interrupted"}}};
}
/// True for states a job never leaves.
[[nodiscard]] bool is_final(JobState state) noexcept;

struct JobRecord {
  std::string id;
  protocol::JobSpec spec;
  JobState state = JobState::submitted;
  std::string reason;         ///< why it failed / was cancelled / interrupted
  std::string material_hash;  ///< content hash of the material profile the plan used
  std::string plan_dir;       ///< where the plan's outputs are
  nlohmann::json plan_result = nlohmann::json::object();  ///< paths of pattern PDF, vented model, report...
  /// The plan's formability findings (formability.json's "findings": kind, severity, message, ...).
  nlohmann::json findings = nlohmann::json::array();
  double progress = 0.0;  ///< planning progress in [0, 1]
  std::int64_t created_unix_ms = 0;
  std::int64_t updated_unix_ms = 0;
};

struct StateChange {
  JobState state;
  std::string reason;
  std::int64_t unix_ms;
};

struct AuditEntry {
  std::int64_t clock_ns;  ///< the daemon's (injected) clock
  std::int64_t unix_ms;   ///< wall time, for people
  std::string output;     ///< "heater" | "pump"
  bool on;
  std::string job_id;  ///< "" when no job was forming
};

/// What restart recovery changed.
struct Recovery {
  std::vector<std::string> interrupted;  ///< were forming: their sheet must be discarded
  std::vector<std::string> requeued;     ///< were planning or submitted: planning resumes
};

/// Thrown for SQLite failures, naming the database file and the statement's problem.
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class JobStore {
 public:
  /// Opens (creating) the database at `path` in WAL mode. Throws StoreError.
  explicit JobStore(const std::filesystem::path& path);
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  /// Stores a new job in state submitted and returns it with its id ("j1", "j2", ...). `spool_file`: the
  /// name the spool gives the job's file in accepted/ ("" from the socket), committed with the job so a
  /// file the daemon died holding is taken once (find_spooled).
  JobRecord create(const protocol::JobSpec& spec, const std::string& spool_file = "");
  /// The job created from the spool file `spool_file` (its name in accepted/), if any; the newest.
  [[nodiscard]] std::optional<JobRecord> find_spooled(const std::string& spool_file) const;
  /// Moves a job to `state` and appends the change to its history.
  void set_state(const std::string& id, JobState state, const std::string& reason = "");
  /// Records the planning result and its formability findings (a JSON array).
  void set_plan(const std::string& id, const std::string& material_hash, const std::string& plan_dir,
                const nlohmann::json& result, const nlohmann::json& findings = nlohmann::json::array());
  /// Progress in [0, 1] (not in the history).
  void set_progress(const std::string& id, double progress);
  [[nodiscard]] std::optional<JobRecord> get(const std::string& id) const;
  /// All jobs, oldest first.
  [[nodiscard]] std::vector<JobRecord> list() const;
  [[nodiscard]] std::vector<StateChange> history(const std::string& id) const;
  /// Appends one output change to the audit log.
  void audit(const AuditEntry& entry);
  /// The audit log, oldest first.
  [[nodiscard]] std::vector<AuditEntry> audit_log() const;
  /// Seconds on the daemon's clock the heater was on for `job_id`: the sum of the audit log's on-to-off
  /// intervals recorded for the job (an interval still open is not counted).
  [[nodiscard]] double heater_on_seconds(const std::string& job_id) const;
  /// After a restart: forming -> interrupted, planning -> submitted (resumes). Returns what changed.
  Recovery recover();

 private:
  void exec(const char* sql);
  /// Ends a failed transaction, keeping the error that failed it.
  void rollback() noexcept;
  [[nodiscard]] bool has_column(const char* table, const char* column) const;
  sqlite3* db_ = nullptr;
  std::string path_;
};

}  // namespace thermoform::daemon_core
