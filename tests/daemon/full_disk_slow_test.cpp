// A full disk under the real thermoformd: its state and output directories on a small tmpfs that the
// test fills to the last byte. Jobs submitted then fail with a reason naming the disk (or are refused
// with one), no half-written output is left, the store stays sound, the machine stays safe and the
// daemon plans again once space is freed. Needs root (mount); skipped otherwise.
#include <sys/mount.h>

#include <cerrno>
#include <cstring>

#include <gtest/gtest.h>

#include "thermoform/daemon_core/rpc_client.hpp"

#include "support/machine_rig.hpp"
#include "support/store_probe.hpp"

using namespace thermoform::daemon_core::testing;
using nlohmann::json;
using thermoform::daemon_core::RpcClient;
using namespace std::chrono_literals;

namespace {

/// A tmpfs of `size` mounted on `dir` for the test's lifetime.
class SmallDisk {
 public:
  SmallDisk(fs::path dir, const std::string& size) : dir_(std::move(dir))
  {
    fs::create_directories(dir_);
    if (::mount("tmpfs", dir_.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, ("size=" + size).c_str()) != 0) {
      error_ = std::strerror(errno);
    }
  }
  ~SmallDisk()
  {
    if (error_.empty()) {
      ::umount2(dir_.c_str(), MNT_DETACH);
    }
  }
  SmallDisk(const SmallDisk&) = delete;
  SmallDisk& operator=(const SmallDisk&) = delete;
  [[nodiscard]] const std::string& error() const { return error_; }

  /// Writes zeros to DIR/filler until the disk refuses, then gives `leave_bytes` back.
  void fill(std::uintmax_t leave_bytes = 0) const
  {
    const int fd = ::open((dir_ / "filler").c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    std::vector<char> block(1 << 16, 0);
    for (std::size_t size = block.size(); size > 0; size /= 2) {
      while (::write(fd, block.data(), size) == static_cast<ssize_t>(size)) {
      }
    }
    ::close(fd);
    const auto size = fs::file_size(dir_ / "filler");
    fs::resize_file(dir_ / "filler", size - std::min(size, leave_bytes));
  }
  void free_space() const { fs::remove(dir_ / "filler"); }

 private:
  fs::path dir_;
  std::string error_;
};

bool has_half_written_output(const fs::path& out_dir)
{
  if (!fs::exists(out_dir)) {
    return false;
  }
  for (const auto& e : fs::recursive_directory_iterator(out_dir)) {
    const auto name = e.path().filename().string();
    if (name.starts_with(".tmp") || name.find(".tmp-") != std::string::npos || name == "summary.json") {
      return true;
    }
  }
  return false;
}

/// job.get until the job leaves submitted/planning (its state), or "" on timeout.
std::string final_or_planned(RpcClient& client, const std::string& id, std::chrono::seconds timeout)
{
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    const std::string state = client.call("job.get", json{{"id", id}})["state"];
    if (state != "submitted" && state != "planning") {
      return state;
    }
    std::this_thread::sleep_for(50ms);
  }
  return "";
}

bool names_the_disk(const std::string& reason)
{
  return reason.find("No space left on device") != std::string::npos ||
         reason.find("disk is full") != std::string::npos;
}

}  // namespace

TEST(FullDisk, PlansFailNamingTheDiskNothingHalfWrittenAndTheDaemonRecovers)
{
  MachineRig rig("fulldisk", 2.0, 1.0);
  if (!rig.binaries_exist()) {
    GTEST_SKIP() << "thermoform-mockdev, thermoformd or thermoformctl not built";
  }
  SmallDisk disk(rig.dir / "disk", "32m");
  if (!disk.error().empty()) {
    GTEST_SKIP() << "cannot mount a tmpfs (" << disk.error() << "): the full-disk test needs root";
  }
  const fs::path spool = rig.dir / "spool";
  rig.daemon_options["state_dir"] = (rig.dir / "disk" / "state").string();
  rig.daemon_options["output_dir"] = (rig.dir / "disk" / "jobs").string();
  rig.daemon_options["spool_dir"] = spool.string();
  ASSERT_TRUE(rig.start_mockdev()) << slurp(rig.dir / "mockdev.log");
  ASSERT_TRUE(rig.start_daemon()) << slurp(rig.dir / "thermoformd.log");
  RpcClient client(rig.socket());
  auto submit = [&](const std::string& name) {
    auto job = coarse_tile_job(rig.src);
    job["name"] = name;
    return client.call("job.submit", json{{"job", job}})["id"].get<std::string>();
  };
  const auto before = submit("before");
  ASSERT_EQ(final_or_planned(client, before, 120s), "planned") << slurp(rig.dir / "thermoformd.log");

  // Room for the store's few pages, none for a plan's outputs: the job is taken, its plan fails.
  disk.fill(256 * 1024);
  std::vector<std::string> accepted_while_full{submit("nearly-full-0"), submit("nearly-full-1")};
  for (const auto& id : accepted_while_full) {
    const auto state = final_or_planned(client, id, 120s);
    ASSERT_EQ(state, "failed") << id << "\n" << slurp(rig.dir / "thermoformd.log");
    const auto job = client.call("job.get", json{{"id", id}});
    EXPECT_TRUE(names_the_disk(job["reason"])) << job["reason"];
    EXPECT_FALSE(has_half_written_output(rig.dir / "disk" / "jobs" / id)) << id;
  }

  // Not a byte left: the store refuses the job, naming the disk.
  disk.free_space();
  disk.fill();
  for (int i = 0; i < 3; ++i) {
    try {
      const auto id = submit("full-" + std::to_string(i));
      // SQLite found room in pages it already had: then the plan is what fails.
      EXPECT_EQ(final_or_planned(client, id, 120s), "failed") << id;
    } catch (const thermoform::protocol::RpcError& e) {
      EXPECT_TRUE(names_the_disk(e.what())) << "job.submit on a full disk: " << e.what();
    }
  }
  // In the spool: the file is not lost while the store cannot take it.
  {
    auto job = coarse_tile_job(rig.src);
    job["name"] = "spooled-while-full";
    std::ofstream(spool / "incoming" / ".late.json") << job.dump();
    fs::rename(spool / "incoming" / ".late.json", spool / "incoming" / "late.json");
  }
  const auto status = client.call("machine.status");
  EXPECT_EQ(status["heater"], false);
  EXPECT_EQ(status["pump"], false);
  EXPECT_EQ(json::parse(rig.mock("state"))["heater"], false);
  {
    StoreProbe store(rig.dir / "disk" / "state" / "jobs.db");
    EXPECT_EQ(store.integrity_check(), "ok");
  }

  disk.free_space();
  const auto after = submit("after");
  EXPECT_EQ(final_or_planned(client, after, 120s), "planned") << slurp(rig.dir / "thermoformd.log");
  EXPECT_EQ(client.call("job.get", json{{"id", before}})["state"], "planned") << "an earlier plan survives";
  // The spool file waited in incoming/ (or was taken) and is a job now, exactly once.
  const auto until = std::chrono::steady_clock::now() + 20s;
  int spooled = 0;
  while (std::chrono::steady_clock::now() < until) {
    spooled = 0;
    const json listed = client.call("job.list");
    for (const auto& j : listed["jobs"]) {
      spooled += j["job"].value("name", "") == "spooled-while-full" ? 1 : 0;
    }
    if (spooled > 0 && !fs::exists(spool / "incoming" / "late.json")) {
      break;
    }
    std::this_thread::sleep_for(100ms);
  }
  EXPECT_EQ(spooled, 1);
  EXPECT_TRUE(fs::exists(spool / "accepted" / "late.json"));
  rig.daemon->stop(SIGTERM);
}
