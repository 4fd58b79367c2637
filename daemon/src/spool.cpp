#include "thermoform/daemon_core/spool.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/inotify.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "thermoform/base/strict_json.hpp"
#include "thermoform/daemon_core/daemon.hpp"

namespace thermoform::daemon_core {

namespace fs = std::filesystem;

namespace {

constexpr std::uintmax_t max_job_file_bytes = 1 << 20;
constexpr int retry_seconds = 2;

/// A free name in `dir` for `name` (adds .1, .2 ... so nothing already there is overwritten).
fs::path free_name(const fs::path& dir, const std::string& name)
{
  fs::path candidate = dir / name;
  for (int i = 1; fs::exists(fs::symlink_status(candidate)); ++i) {
    candidate = dir / fmt::format("{}.{}", name, i);
  }
  return candidate;
}

void write_atomically(const fs::path& path, const std::string& text)
{
  const fs::path temp = path.parent_path() / ("." + path.filename().string() + ".tmp");
  {
    std::ofstream out(temp, std::ios::trunc);
    out << text;
    if (!out) {
      throw std::runtime_error(fmt::format("{}: cannot write", temp.string()));
    }
  }
  fs::rename(temp, path);
}

}  // namespace

Spool::Spool(asio::io_context& io, fs::path spool_dir, Daemon& daemon)
    : io_(io), dir_(std::move(spool_dir)), daemon_(daemon), retry_(io)
{
}

Spool::~Spool()
{
  stop();
}

void Spool::start()
{
  for (const char* sub : {"incoming", "accepted", "rejected"}) {
    std::error_code ec;
    fs::create_directories(dir_ / sub, ec);
    if (ec) {
      throw std::runtime_error(fmt::format("{}: {}", (dir_ / sub).string(), ec.message()));
    }
  }
  inotify_fd_ = ::inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
  if (inotify_fd_ < 0 ||
      ::inotify_add_watch(inotify_fd_, (dir_ / "incoming").c_str(), IN_CLOSE_WRITE | IN_MOVED_TO) < 0) {
    throw std::runtime_error(
        fmt::format("{}: inotify: {}", (dir_ / "incoming").string(), std::strerror(errno)));
  }
  stream_.emplace(io_, inotify_fd_);
  // Files that arrived while the daemon was down were closed long ago.
  process_waiting();
  read_events();
}

void Spool::process_waiting()
{
  std::vector<std::string> waiting;
  for (const auto& entry : fs::directory_iterator(dir_ / "incoming")) {
    const auto name = entry.path().filename().string();
    if (entry.is_regular_file() && !name.starts_with(".")) {
      waiting.push_back(name);
    }
  }
  std::sort(waiting.begin(), waiting.end());
  for (const auto& name : waiting) {
    (void)process(name);
  }
}

void Spool::schedule_retry()
{
  if (retry_pending_ || !stream_) {
    return;
  }
  retry_pending_ = true;
  retry_.expires_after(std::chrono::seconds(retry_seconds));
  retry_.async_wait([this](const std::error_code& ec) {
    retry_pending_ = false;
    if (!ec && stream_) {
      process_waiting();
    }
  });
}

void Spool::stop()
{
  retry_.cancel();
  if (stream_) {
    std::error_code ignored;
    stream_->close(ignored);  // closes inotify_fd_ too
    stream_.reset();
    inotify_fd_ = -1;
  }
}

void Spool::read_events()
{
  stream_->async_read_some(asio::buffer(buffer_), [this](const std::error_code& ec, std::size_t n) {
    if (ec) {
      if (ec != asio::error::operation_aborted) {
        spdlog::error("spool {}: inotify read failed: {}", dir_.string(), ec.message());
      }
      return;
    }
    std::size_t offset = 0;
    while (offset + sizeof(inotify_event) <= n) {
      inotify_event event{};
      std::memcpy(&event, buffer_.data() + offset, sizeof(event));
      std::string name;
      if (event.len > 0) {
        name = std::string(buffer_.data() + offset + sizeof(inotify_event));
      }
      offset += sizeof(inotify_event) + event.len;
      if ((event.mask & IN_Q_OVERFLOW) != 0) {
        spdlog::warn("spool {}: inotify queue overflowed; restart the daemon to pick up missed files",
                     dir_.string());
      }
      if (!name.empty() && !name.starts_with(".") && (event.mask & IN_ISDIR) == 0) {
        (void)process(name);
      }
    }
    read_events();
  });
}

SpoolOutcome Spool::process(const std::string& name)
{
  SpoolOutcome outcome;
  const fs::path incoming = dir_ / "incoming";
  const fs::path file = incoming / name;
  if (!fs::is_regular_file(fs::symlink_status(file))) {
    outcome.error = fmt::format("{}: not a regular file", file.string());
    return outcome;  // gone already, or a symlink/dir: left alone
  }
  std::optional<protocol::JobSpec> spec;
  try {
    if (fs::file_size(file) > max_job_file_bytes) {
      throw std::runtime_error(fmt::format("larger than {} bytes", max_job_file_bytes));
    }
    std::ifstream in(file);
    std::stringstream text;
    text << in.rdbuf();
    spec = daemon_.validate_job(base::parse_json_text(text.str(), ""), incoming);
  } catch (const std::exception& e) {
    outcome.error = fmt::format("{}: {}", name, e.what());
  }
  try {
    if (spec) {
      // The job is committed under its accepted/ name before the file moves there: a daemon killed in
      // between finds the file still in incoming/ and its job by that name, and only moves it; the other
      // order would lose the job with the file already in accepted/.
      outcome.moved_to = free_name(dir_ / "accepted", name);
      const std::string accepted_name = outcome.moved_to.filename().string();
      auto earlier = daemon_.store().find_spooled(accepted_name);
      if (earlier && protocol::to_json(earlier->spec) == protocol::to_json(*spec)) {
        outcome.job_id = earlier->id;
        spdlog::info("spool: {} was already accepted as job {} (the daemon stopped before moving it)", name,
                     earlier->id);
      } else {
        outcome.job_id = daemon_.submit(*spec, accepted_name).id;
        spdlog::info("spool: {} accepted as job {}", name, outcome.job_id);
      }
      fs::rename(file, outcome.moved_to);
      outcome.accepted = true;
    } else {
      // The reason first, then the file: a file in rejected/ always has its NAME.error.json.
      outcome.moved_to = free_name(dir_ / "rejected", name);
      write_atomically(outcome.moved_to.string() + ".error.json",
                       nlohmann::json{{"file", name}, {"error", outcome.error}}.dump(2) + "\n");
      fs::rename(file, outcome.moved_to);
      spdlog::warn("spool: rejected {}", outcome.error);
    }
  } catch (const std::exception& e) {
    // The store or the disk refused (a full disk): the file stays in incoming/ and is tried again.
    spdlog::error("spool: {}: {} (left in incoming/, retried in {} s)", name, e.what(), retry_seconds);
    outcome.accepted = false;
    outcome.error = e.what();
    outcome.moved_to.clear();
    schedule_retry();
  }
  return outcome;
}

}  // namespace thermoform::daemon_core
