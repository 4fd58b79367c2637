#include "thermoform/daemon_core/job_store.hpp"

#include <fmt/format.h>
#include <sqlite3.h>

#include <chrono>

namespace thermoform::daemon_core {

bool is_final(JobState state) noexcept
{
  return state == JobState::done || state == JobState::failed || state == JobState::cancelled ||
         state == JobState::interrupted;
}

namespace {

// A row whose state no JobState names is refused, not read as some default state.
JobState stored_state(const std::string& name)
{
  if (auto state = base::from_name<JobState>(name)) {
    return *state;
  }
  throw std::invalid_argument("unknown job state " + name);
}

std::int64_t unix_ms_now()
{
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// One prepared statement, finalised on scope exit.
class Statement {
 public:
  Statement(sqlite3* db, const std::string& path, const char* sql) : db_(db), path_(path)
  {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) {
      throw StoreError(fmt::format("{}: {}", path, sqlite3_errmsg(db)));
    }
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int index, const std::string& value)
  {
    sqlite3_bind_text(stmt_, index, value.c_str(), static_cast<int>(value.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& bind(int index, std::int64_t value)
  {
    sqlite3_bind_int64(stmt_, index, value);
    return *this;
  }
  Statement& bind(int index, double value)
  {
    sqlite3_bind_double(stmt_, index, value);
    return *this;
  }
  /// True while a row is available.
  bool step()
  {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) {
      return true;
    }
    if (rc != SQLITE_DONE) {
      throw StoreError(fmt::format("{}: {}", path_, sqlite3_errmsg(db_)));
    }
    return false;
  }
  std::string text(int column) const
  {
    const auto* p = sqlite3_column_text(stmt_, column);
    return p ? reinterpret_cast<const char*>(p) : "";
  }
  std::int64_t integer(int column) const { return sqlite3_column_int64(stmt_, column); }
  double real(int column) const { return sqlite3_column_double(stmt_, column); }

 private:
  sqlite3* db_;
  const std::string& path_;
  sqlite3_stmt* stmt_ = nullptr;
};

constexpr const char* job_columns =
    "id, spec, state, reason, material_hash, plan_dir, plan_result, progress, created_ms, updated_ms, "
    "findings";

JobRecord read_job(const Statement& s)
{
  JobRecord r;
  r.id = s.text(0);
  r.spec = protocol::parse_job_spec(nlohmann::json::parse(s.text(1)));
  r.state = stored_state(s.text(2));
  r.reason = s.text(3);
  r.material_hash = s.text(4);
  r.plan_dir = s.text(5);
  r.plan_result = nlohmann::json::parse(s.text(6));
  r.progress = s.real(7);
  r.created_unix_ms = s.integer(8);
  r.updated_unix_ms = s.integer(9);
  r.findings = nlohmann::json::parse(s.text(10));
  return r;
}

}  // namespace

JobStore::JobStore(const std::filesystem::path& path) : path_(path.string())
{
  if (sqlite3_open_v2(path_.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    throw StoreError(fmt::format("{}: cannot open: {}", path_, why));
  }
  sqlite3_busy_timeout(db_, 2000);
  exec("PRAGMA journal_mode=WAL");
  // FULL: an output change in the audit log survives a power cut, at a cost we can afford (a few per job).
  exec("PRAGMA synchronous=FULL");
  exec("PRAGMA foreign_keys=ON");
  exec(
      "CREATE TABLE IF NOT EXISTS jobs (seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT UNIQUE NOT NULL,"
      " spec TEXT NOT NULL, state TEXT NOT NULL, reason TEXT NOT NULL DEFAULT '',"
      " material_hash TEXT NOT NULL DEFAULT '', plan_dir TEXT NOT NULL DEFAULT '',"
      " plan_result TEXT NOT NULL DEFAULT '{}', progress REAL NOT NULL DEFAULT 0,"
      " created_ms INTEGER NOT NULL, updated_ms INTEGER NOT NULL)");
  // Stores made before the findings and spool_file columns get them, empty for their jobs.
  if (!has_column("jobs", "findings")) {
    exec("ALTER TABLE jobs ADD COLUMN findings TEXT NOT NULL DEFAULT '[]'");
  }
  if (!has_column("jobs", "spool_file")) {
    exec("ALTER TABLE jobs ADD COLUMN spool_file TEXT NOT NULL DEFAULT ''");
  }
  exec("CREATE INDEX IF NOT EXISTS jobs_spool_file ON jobs (spool_file) WHERE spool_file != ''");
  exec(
      "CREATE TABLE IF NOT EXISTS job_history (seq INTEGER PRIMARY KEY AUTOINCREMENT,"
      " job_id TEXT NOT NULL REFERENCES jobs(id), state TEXT NOT NULL, reason TEXT NOT NULL,"
      " unix_ms INTEGER NOT NULL)");
  exec(
      "CREATE TABLE IF NOT EXISTS audit (seq INTEGER PRIMARY KEY AUTOINCREMENT, clock_ns INTEGER NOT NULL,"
      " unix_ms INTEGER NOT NULL, output TEXT NOT NULL, is_on INTEGER NOT NULL, job_id TEXT NOT NULL)");
}

JobStore::~JobStore()
{
  sqlite3_close(db_);
}

bool JobStore::has_column(const char* table, const char* column) const
{
  Statement s(db_, path_,
              fmt::format("SELECT 1 FROM pragma_table_info('{}') WHERE name = ?1", table).c_str());
  s.bind(1, std::string(column));
  return s.step();
}

void JobStore::exec(const char* sql)
{
  char* error = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &error) != SQLITE_OK) {
    std::string why = error ? error : "unknown error";
    sqlite3_free(error);
    throw StoreError(fmt::format("{}: {}", path_, why));
  }
}

void JobStore::rollback() noexcept
{
  // SQLite has already rolled back after some errors (SQLITE_FULL, SQLITE_IOERR): a second ROLLBACK
  // would fail and its "no transaction is active" would hide the error that matters.
  if (sqlite3_get_autocommit(db_) == 0) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
}

JobRecord JobStore::create(const protocol::JobSpec& spec, const std::string& spool_file)
{
  JobRecord r;
  r.spec = spec;
  r.created_unix_ms = r.updated_unix_ms = unix_ms_now();
  exec("BEGIN IMMEDIATE");
  try {
    std::int64_t next = 1;
    {
      Statement s(db_, path_, "SELECT COALESCE(MAX(seq), 0) + 1 FROM jobs");
      if (s.step()) {
        next = s.integer(0);
      }
    }
    r.id = fmt::format("j{}", next);
    Statement s(db_, path_,
                "INSERT INTO jobs (id, spec, state, created_ms, updated_ms, spool_file)"
                " VALUES (?1, ?2, 'submitted', ?3, ?3, ?4)");
    s.bind(1, r.id)
        .bind(2, protocol::to_json(spec).dump())
        .bind(3, r.created_unix_ms)
        .bind(4, spool_file)
        .step();
    Statement h(db_, path_,
                "INSERT INTO job_history (job_id, state, reason, unix_ms) VALUES (?1, 'submitted', '', ?2)");
    h.bind(1, r.id).bind(2, r.created_unix_ms).step();
    exec("COMMIT");
  } catch (...) {
    rollback();
    throw;
  }
  return r;
}

void JobStore::set_state(const std::string& id, JobState state, const std::string& reason)
{
  const auto now = unix_ms_now();
  exec("BEGIN IMMEDIATE");
  try {
    Statement s(db_, path_, "UPDATE jobs SET state = ?2, reason = ?3, updated_ms = ?4 WHERE id = ?1");
    s.bind(1, id).bind(2, std::string(base::name_of(state))).bind(3, reason).bind(4, now).step();
    Statement h(db_, path_,
                "INSERT INTO job_history (job_id, state, reason, unix_ms) VALUES (?1, ?2, ?3, ?4)");
    h.bind(1, id).bind(2, std::string(base::name_of(state))).bind(3, reason).bind(4, now).step();
    exec("COMMIT");
  } catch (...) {
    rollback();
    throw;
  }
}

void JobStore::set_plan(const std::string& id, const std::string& material_hash, const std::string& plan_dir,
                        const nlohmann::json& result, const nlohmann::json& findings)
{
  Statement s(
      db_, path_,
      "UPDATE jobs SET material_hash = ?2, plan_dir = ?3, plan_result = ?4, progress = 1, updated_ms = ?5,"
      " findings = ?6 WHERE id = ?1");
  s.bind(1, id)
      .bind(2, material_hash)
      .bind(3, plan_dir)
      .bind(4, result.dump())
      .bind(5, unix_ms_now())
      .bind(6, findings.dump())
      .step();
}

void JobStore::set_progress(const std::string& id, double progress)
{
  Statement s(db_, path_, "UPDATE jobs SET progress = ?2 WHERE id = ?1");
  s.bind(1, id).bind(2, progress).step();
}

std::optional<JobRecord> JobStore::get(const std::string& id) const
{
  Statement s(db_, path_, fmt::format("SELECT {} FROM jobs WHERE id = ?1", job_columns).c_str());
  s.bind(1, id);
  if (!s.step()) {
    return std::nullopt;
  }
  return read_job(s);
}

std::optional<JobRecord> JobStore::find_spooled(const std::string& spool_file) const
{
  Statement s(db_, path_,
              fmt::format("SELECT {} FROM jobs WHERE spool_file = ?1 ORDER BY seq DESC LIMIT 1", job_columns)
                  .c_str());
  s.bind(1, spool_file);
  if (!s.step()) {
    return std::nullopt;
  }
  return read_job(s);
}

std::vector<JobRecord> JobStore::list() const
{
  Statement s(db_, path_, fmt::format("SELECT {} FROM jobs ORDER BY seq", job_columns).c_str());
  std::vector<JobRecord> jobs;
  while (s.step()) {
    jobs.push_back(read_job(s));
  }
  return jobs;
}

std::vector<StateChange> JobStore::history(const std::string& id) const
{
  Statement s(db_, path_, "SELECT state, reason, unix_ms FROM job_history WHERE job_id = ?1 ORDER BY seq");
  s.bind(1, id);
  std::vector<StateChange> out;
  while (s.step()) {
    out.push_back({stored_state(s.text(0)), s.text(1), s.integer(2)});
  }
  return out;
}

void JobStore::audit(const AuditEntry& e)
{
  Statement s(db_, path_,
              "INSERT INTO audit (clock_ns, unix_ms, output, is_on, job_id) VALUES (?1, ?2, ?3, ?4, ?5)");
  s.bind(1, e.clock_ns)
      .bind(2, e.unix_ms)
      .bind(3, e.output)
      .bind(4, std::int64_t{e.on ? 1 : 0})
      .bind(5, e.job_id);
  s.step();
}

std::vector<AuditEntry> JobStore::audit_log() const
{
  Statement s(db_, path_, "SELECT clock_ns, unix_ms, output, is_on, job_id FROM audit ORDER BY seq");
  std::vector<AuditEntry> out;
  while (s.step()) {
    out.push_back({s.integer(0), s.integer(1), s.text(2), s.integer(3) != 0, s.text(4)});
  }
  return out;
}

double JobStore::heater_on_seconds(const std::string& job_id) const
{
  Statement s(db_, path_,
              "SELECT clock_ns, is_on FROM audit WHERE output = 'heater' AND job_id = ?1 ORDER BY seq");
  s.bind(1, job_id);
  std::optional<std::int64_t> on_since;
  std::int64_t total_ns = 0;
  while (s.step()) {
    if (s.integer(1) != 0) {
      on_since = on_since.value_or(s.integer(0));
    } else if (on_since) {
      total_ns += s.integer(0) - *on_since;
      on_since.reset();
    }
  }
  return static_cast<double>(total_ns) / 1e9;
}

Recovery JobStore::recover()
{
  Recovery recovery;
  for (const auto& job : list()) {
    if (job.state == JobState::forming) {
      set_state(job.id, JobState::interrupted, "the daemon stopped while forming: discard the sheet");
      recovery.interrupted.push_back(job.id);
    } else if (job.state == JobState::planning) {
      set_state(job.id, JobState::submitted, "planning restarts after a daemon restart");
      recovery.requeued.push_back(job.id);
    } else if (job.state == JobState::submitted) {
      recovery.requeued.push_back(job.id);
    }
  }
  return recovery;
}

}  // namespace thermoform::daemon_core
