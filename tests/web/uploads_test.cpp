// When upload folders go: kept while a job names them and for the retention after it ended, an unclaimed
// one after its grace, nothing when the job list is unknown, and nothing outside the upload directory.
#include "thermoform/web/uploads.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

namespace fs = std::filesystem;
using namespace thermoform::web;
using namespace std::chrono_literals;
using nlohmann::json;

namespace {

const std::string a = "upload-00000000000000aa";
const std::string b = "upload-00000000000000bb";
const std::string c = "upload-00000000000000cc";

/// A fixed "now" (the tests choose the time; nothing sleeps).
const WallClock::time_point now = WallClock::time_point(1'800'000'000'000ms);

std::int64_t unix_ms(WallClock::time_point t)
{
  return std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count();
}

json job(const std::string& state, const std::string& model, WallClock::time_point updated)
{
  return {{"id", "j"}, {"state", state}, {"job", {{"model", model}}}, {"updated_unix_ms", unix_ms(updated)}};
}

}  // namespace

TEST(Uploads, FolderNames)
{
  EXPECT_TRUE(is_upload_folder_name(a));
  EXPECT_TRUE(is_upload_folder_name(new_upload_folder_name()));
  EXPECT_NE(new_upload_folder_name(), new_upload_folder_name());
  for (const char* bad :
       {"upload-", "upload-00000000000000a", "upload-00000000000000aaa", "upload-00000000000000AA", "..",
        "upload-0000000000000/aa", "x-00000000000000aaaa"}) {
    EXPECT_FALSE(is_upload_folder_name(bad)) << bad;
  }
}

TEST(Uploads, KeptWhileAJobRunsAndForTheRetentionAfterItEnded)
{
  const fs::path dir = "/var/lib/thermoform/spool/web";
  const UploadRetention keep{168h, 1h};
  const std::vector<UploadFolder> folders{{a, now - 1000h}, {b, now - 1000h}, {c, now - 1000h}};
  const json list{{"jobs",
                   {job("forming", (dir / a / "m.stl").string(), now - 500h),
                    job("done", (dir / b / "m.stl").string(), now - 169h),
                    job("failed", (dir / c / "m.stl").string(), now - 167h)}}};
  EXPECT_EQ(upload_folders_to_remove(folders, list, dir, now, keep), std::vector<std::string>{b})
      << "a: its job still forms; b: ended 169 h ago; c: ended only 167 h ago";
  EXPECT_EQ(upload_folders_to_remove(folders, list, dir, now + 2h, keep), (std::vector<std::string>{b, c}));

  // A folder two jobs name stays until the later one has ended long enough.
  const json two{{"jobs",
                  {job("done", (dir / a / "m.stl").string(), now - 200h),
                   job("planned", (dir / a / "m.stl").string(), now - 200h)}}};
  EXPECT_TRUE(upload_folders_to_remove({{a, now - 1000h}}, two, dir, now, keep).empty());
}

TEST(Uploads, AnUnclaimedFolderGoesAfterItsGraceAndNothingWithoutAJobList)
{
  const fs::path dir = "/srv/uploads";
  const UploadRetention keep{168h, 1h};
  const std::vector<UploadFolder> folders{{a, now - 2h}, {b, now - 10min}};
  const json none{{"jobs", json::array()}};
  EXPECT_EQ(upload_folders_to_remove(folders, none, dir, now, keep), std::vector<std::string>{a})
      << "b may be a submission on its way";
  EXPECT_TRUE(upload_folders_to_remove(folders, json{{"method", "job.list"}}, dir, now, keep).empty());
  EXPECT_TRUE(upload_folder_in_use(json::object(), dir, a)) << "unknown counts as in use";
  EXPECT_FALSE(upload_folder_in_use(none, dir, a));
  // Only the model, texture or vent file inside the folder claims it; a path that merely shares a prefix
  // does not.
  const json near{{"jobs", {job("planned", "/srv/uploads-old/" + a + "/m.stl", now)}}};
  EXPECT_FALSE(upload_folder_in_use(near, dir, a));
  json textured = job("planned", "/srv/models/m.stl", now);
  textured["job"]["texture"] = "/srv/uploads/" + a + "/t.png";
  EXPECT_TRUE(upload_folder_in_use(json{{"jobs", {textured}}}, dir, a));
}

TEST(Uploads, RemovalStaysInsideTheUploadDirectory)
{
  const fs::path root = fs::temp_directory_path() / ("tfweb_uploads_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const auto dir = root / "uploads";
  fs::create_directories(dir / a);
  std::ofstream(dir / a / "m.stl") << "solid m\n";
  fs::create_directories(root / "elsewhere");
  std::ofstream(root / "elsewhere" / "keep.txt") << "keep";
  fs::create_directory_symlink(root / "elsewhere", dir / b);  // a link with an upload folder's name
  fs::create_directory_symlink(root / "elsewhere", dir / a / "link");
  fs::create_directories(dir / "notes");

  const auto listed = list_upload_folders(dir);
  ASSERT_EQ(listed.size(), 1U) << "symlinks and other names are not upload folders";
  EXPECT_EQ(listed[0].name, a);
  EXPECT_LE(WallClock::now() - listed[0].modified, 1min);

  EXPECT_FALSE(remove_upload_folder(dir, b)) << "a symlink is never followed";
  EXPECT_FALSE(remove_upload_folder(dir, "../elsewhere"));
  EXPECT_FALSE(remove_upload_folder(dir, "notes"));
  EXPECT_TRUE(remove_upload_folder(dir, a));
  EXPECT_FALSE(fs::exists(dir / a));
  EXPECT_TRUE(fs::exists(root / "elsewhere" / "keep.txt")) << "a link inside is removed, not its target";
  EXPECT_TRUE(fs::is_symlink(dir / b));
  EXPECT_TRUE(fs::exists(dir / "notes"));
  fs::remove_all(root);
}
