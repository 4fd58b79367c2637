#pragma once
// Reads a daemon's jobs.db from outside the daemon, with SQLite itself (not through JobStore), the way
// an operator's sqlite3 would: the storage tests check what a killed daemon left on disk.

#include <sqlite3.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace thermoform::daemon_core::testing {

struct StoredJob {
  std::string id;
  std::string name;  ///< the job's "name" field: the tests tag each submission with a unique one
  std::string state;
  std::string reason;
};

struct StoredAudit {
  std::int64_t clock_ns = 0;
  std::string output;
  bool on = false;
  std::string job_id;
};

class StoreProbe {
 public:
  /// Opens the store read-write (so a WAL left by a killed daemon is recovered, as the daemon would).
  explicit StoreProbe(const std::filesystem::path& db)
  {
    if (sqlite3_open_v2(db.c_str(), &db_, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
      const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
      sqlite3_close(db_);
      throw std::runtime_error(db.string() + ": " + why);
    }
    sqlite3_busy_timeout(db_, 5000);
  }
  ~StoreProbe() { sqlite3_close(db_); }
  StoreProbe(const StoreProbe&) = delete;
  StoreProbe& operator=(const StoreProbe&) = delete;

  /// PRAGMA integrity_check's rows joined by newlines: "ok" for a sound database.
  std::string integrity_check() const
  {
    std::string out;
    for (const auto& row : rows("PRAGMA integrity_check", 1)) {
      out += (out.empty() ? "" : "\n") + row[0];
    }
    return out;
  }

  std::vector<StoredJob> jobs() const
  {
    std::vector<StoredJob> out;
    for (const auto& r :
         rows("SELECT id, COALESCE(json_extract(spec, '$.name'), ''), state, reason FROM jobs ORDER BY seq",
              4)) {
      out.push_back({r[0], r[1], r[2], r[3]});
    }
    return out;
  }

  std::vector<StoredAudit> audit() const
  {
    std::vector<StoredAudit> out;
    for (const auto& r : rows("SELECT clock_ns, output, is_on, job_id FROM audit ORDER BY seq", 4)) {
      out.push_back({std::stoll(r[0]), r[1], r[2] == "1", r[3]});
    }
    return out;
  }

 private:
  std::vector<std::vector<std::string>> rows(const char* sql, int columns) const
  {
    sqlite3_stmt* stmt = nullptr;
    if (sqlite3_prepare_v2(db_, sql, -1, &stmt, nullptr) != SQLITE_OK) {
      throw std::runtime_error(std::string(sql) + ": " + sqlite3_errmsg(db_));
    }
    std::vector<std::vector<std::string>> out;
    int rc = SQLITE_OK;
    while ((rc = sqlite3_step(stmt)) == SQLITE_ROW) {
      auto& row = out.emplace_back();
      for (int c = 0; c < columns; ++c) {
        const auto* text = sqlite3_column_text(stmt, c);
        row.emplace_back(text ? reinterpret_cast<const char*>(text) : "");
      }
    }
    sqlite3_finalize(stmt);
    if (rc != SQLITE_DONE) {
      throw std::runtime_error(std::string(sql) + ": " + sqlite3_errmsg(db_));
    }
    return out;
  }

  sqlite3* db_ = nullptr;
};

}  // namespace thermoform::daemon_core::testing
