// The whole job from the page: thermoform-mockdev (Modbus TCP) + thermoformd + thermoform-web + headless
// Chromium. A screenshot of each stage goes to the test's build directory (dashboard-NN-stage.png).
#include <atomic>
#include <cctype>
#include <csignal>
#include <thread>

#include <gtest/gtest.h>

#include "thermoform/daemon_core/rpc_client.hpp"

#include "support/chromium.hpp"
#include "support/web_rig.hpp"

using thermoform::daemon_core::RpcClient;
using thermoform::daemon_core::testing::MachineRig;
using thermoform::daemon_core::testing::slurp;
using namespace thermoform::web::testing;
using namespace std::chrono_literals;

namespace {

std::string test_name()
{
  return ::testing::UnitTest::GetInstance()->current_test_info()->name();
}

const fs::path artefacts = fs::path(THERMOFORM_BINARY_DIR) / "tests/web";

std::string js_string(const std::string& s)
{
  return nlohmann::json(s).dump();
}

double steady_ms()
{
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

TEST(Dashboard, TheWholeJobFromThePageThenTheEstopButtonFaultsTheMachine)
{
  MachineRig rig(test_name(), 3.0, 1.0);
  if (!rig.binaries_exist() || chromium_binary().empty()) {
    GTEST_SKIP() << "needs thermoform-mockdev, thermoformd, thermoformctl and chromium";
  }
  ASSERT_TRUE(rig.start_mockdev()) << slurp(rig.dir / "mockdev.log");
  ASSERT_TRUE(rig.start_daemon()) << slurp(rig.dir / "thermoformd.log");
  WebProcess web(rig.dir, rig.socket(), rig.dir / "uploads");
  Chromium browser(rig.dir);
  browser.open(web.url);
  ASSERT_TRUE(browser.wait_for("document.getElementById('link').classList.contains('up')", 20s))
      << slurp(rig.dir / "thermoform-web.log");
  ASSERT_TRUE(browser.wait_for("document.getElementById('step').textContent === 'idle'", 10s));
  browser.screenshot(artefacts / "dashboard-01-connected.png");

  // Submit by upload, as the operator would: the model file chosen in the form.
  browser.eval("document.querySelector('[data-view=jobs]').click()");
  ASSERT_TRUE(browser.wait_for("document.querySelector('#material option[value=\"test-fast\"]')", 10s))
      << "the rig's material comes from profiles.list";
  browser.set_file("#model-file", fs::path(THERMOFORM_SOURCE_DIR) / "config/examples/tile.obj");
  browser.eval("document.getElementById('material').value = 'test-fast'");
  browser.eval("document.getElementById('job-name').value = 'page job'");
  browser.eval("document.getElementById('submit').click()");
  ASSERT_TRUE(browser.wait_for("document.querySelector('#jobs tbody tr')", 20s))
      << browser.eval("document.getElementById('submit-status').textContent");
  const std::string id = browser.eval("document.querySelector('#jobs tbody tr').dataset.job");
  const auto row = "document.querySelector('#jobs tr[data-job=" + js_string(id) + "]')";
  const auto state = row + ".querySelector('.state').textContent";
  if (browser.wait_for(state + " === 'planning' && " + row + ".querySelector('progress')", 30s, 10ms)) {
    browser.screenshot(artefacts / "dashboard-02-planning.png");
  }
  ASSERT_TRUE(browser.wait_for(state + " === 'planned'", 240s, 200ms)) << rig.ctl("show " + id).second;
  EXPECT_EQ(
      rig.ctl_json("show " + id)["job"]["model"].get<std::string>().rfind((rig.dir / "uploads").string(), 0),
      0U)
      << "the daemon planned the uploaded copy";
  browser.screenshot(artefacts / "dashboard-03-planned.png");

  browser.eval(row + ".querySelector('.form-job').click()");
  ASSERT_TRUE(browser.wait_for("!document.getElementById('confirm-sheet_loaded').hidden", 20s));
  browser.screenshot(artefacts / "dashboard-04-sheet-prompt.png");
  browser.eval("document.getElementById('confirm-sheet_loaded').click()");
  ASSERT_TRUE(browser.wait_for("document.getElementById('heater').textContent === 'ON'", 10s));
  browser.screenshot(artefacts / "dashboard-05-heating.png");

  ASSERT_TRUE(browser.wait_for("!document.getElementById('alarm').hidden", 20s, 20ms))
      << "the end-of-heating alarm did not show";
  const std::string countdown = browser.eval("document.getElementById('alarm-countdown').textContent");
  EXPECT_TRUE(!countdown.empty() && std::isdigit(static_cast<unsigned char>(countdown[0])) &&
              std::stod(countdown) > 0.0)
      << "the transfer deadline counts down: " << countdown;
  EXPECT_EQ(browser.eval("document.title"), "HEATING DONE: load the model");
  browser.screenshot(artefacts / "dashboard-06-heating-done-alarm.png");

  ASSERT_TRUE(browser.wait_for("!document.getElementById('confirm-removed').hidden", 60s));
  EXPECT_EQ(browser.eval("document.getElementById('alarm').hidden"), true)
      << "the alarm ends with the transfer";
  browser.screenshot(artefacts / "dashboard-07-removed-prompt.png");
  browser.eval("document.getElementById('confirm-removed').click()");
  ASSERT_TRUE(browser.wait_for("window.dashboard.jobs.get(" + js_string(id) + ")?.state === 'done'", 20s));
  browser.eval("document.querySelector('[data-view=history]').click()");
  ASSERT_TRUE(browser.wait_for("document.querySelector('#history tbody tr')", 5s));
  browser.screenshot(artefacts / "dashboard-08-done-history.png");
  EXPECT_EQ(rig.ctl_json("show " + id)["state"], "done");
  const std::string heater_seconds =
      browser.eval("document.querySelector('#history tbody tr').cells[5].textContent");
  ASSERT_FALSE(heater_seconds.empty()) << "the history shows the heater's on-time";
  EXPECT_NEAR(std::stod(heater_seconds), 3.0, 0.5) << "heater on-time from the daemon's audit log";

  // The pattern shows as a picture and downloads through the job's output table.
  browser.eval("document.querySelector('[data-view=jobs]').click()");
  browser.eval(row + ".click()");
  ASSERT_TRUE(browser.wait_for("document.querySelector('#pictures img')?.complete", 10s));
  EXPECT_EQ(browser.eval("fetch('/api/jobs/" + id + "/outputs/pattern_pdf').then(r => r.status)"), 200);
  browser.screenshot(artefacts / "dashboard-09-outputs.png");

  const double clicked = steady_ms();
  browser.eval("document.getElementById('estop').click()");
  ASSERT_TRUE(browser.wait_for("!document.getElementById('fault').hidden", 5s));
  browser.eval("document.querySelector('[data-view=machine]').click()");
  browser.screenshot(artefacts / "dashboard-10-estop.png");
  auto status = rig.ctl_json("status");
  EXPECT_EQ(status["faulted"], true);
  EXPECT_NE(status["fault_reason"].get<std::string>().find("e-stop"), std::string::npos) << status.dump();
  EXPECT_LT(steady_ms() - clicked, 5000.0);

  // The daemon restarts: the page says so and reconnects by itself.
  rig.daemon->stop(SIGTERM);
  ASSERT_TRUE(browser.wait_for("document.getElementById('link').classList.contains('down')", 10s));
  browser.screenshot(artefacts / "dashboard-11-daemon-restarting.png");
  ASSERT_TRUE(rig.start_daemon()) << slurp(rig.dir / "thermoformd.log");
  ASSERT_TRUE(browser.wait_for("document.getElementById('link').classList.contains('up')", 20s));
  EXPECT_TRUE(browser.wait_for("window.dashboard.jobs.get(" + js_string(id) + ")?.state === 'done'", 5s))
      << "the job list is read again after the reconnect";
}

// A job file from the page: the daemon's list fills the choices, a good job file (with the model it names
// beside it) is listed, a bad one shows the daemon's error in one line and leaves no upload behind, and
// the mock device's sheet sensor shows.
TEST(Dashboard, JobFilesProfilesAndTheSheetTemperature)
{
  MachineRig rig(test_name(), 3.0, 1.0);
  if (!rig.binaries_exist() || chromium_binary().empty()) {
    GTEST_SKIP() << "needs thermoform-mockdev, thermoformd, thermoformctl and chromium";
  }
  ASSERT_TRUE(rig.start_mockdev()) << slurp(rig.dir / "mockdev.log");
  ASSERT_TRUE(rig.start_daemon()) << slurp(rig.dir / "thermoformd.log");
  const auto uploads = rig.dir / "uploads";
  WebProcess web(rig.dir, rig.socket(), uploads);
  Chromium browser(rig.dir);
  browser.open(web.url);
  ASSERT_TRUE(browser.wait_for("document.getElementById('link').classList.contains('up')", 20s))
      << slurp(rig.dir / "thermoform-web.log");

  // mockdev's sheet sensor: 20.0 C at rest (input register 3).
  ASSERT_TRUE(browser.wait_for("document.getElementById('sheet-temp').textContent === '20.0 °C'", 10s))
      << browser.eval("document.getElementById('sheet-temp').textContent");

  // The choices are the daemon's profiles (the rig has test-fast, not the shipped pe-1mm), with numbers.
  browser.eval("document.querySelector('[data-view=jobs]').click()");
  ASSERT_TRUE(browser.wait_for("document.querySelector('#material option')", 10s));
  EXPECT_EQ(browser.eval("[...document.querySelectorAll('#material option')].map(o => o.value).join(',')"),
            "test-fast");
  EXPECT_EQ(browser.eval("[...document.querySelectorAll('#machine option')].map(o => o.value).join(',')"),
            "paper-former");
  EXPECT_EQ(browser.eval("document.getElementById('material-info').textContent"),
            "1.00 mm sheet, heat 3 s, transfer ≤ 20 s");
  EXPECT_EQ(browser.eval("document.getElementById('machine-info').textContent"),
            "working area 110 × 110 mm, draw ≤ 50 mm");

  // A good job file naming its model by a relative path, chosen together with that model.
  const auto files = rig.dir / "chosen";
  fs::create_directories(files);
  fs::copy_file(fs::path(THERMOFORM_SOURCE_DIR) / "config/examples/tile.obj", files / "tile.obj");
  std::ofstream(files / "tile-job.json") << nlohmann::json{
      {"name", "job file"},
      {"model", "tile.obj"},
      {"material", "test-fast"},
      {"machine", "paper-former"},
      {"plan",
       {{"max_triangle_area_mm2", 20.0}}}}.dump();
  browser.set_files("#job-file", {files / "tile-job.json", files / "tile.obj"});
  browser.eval("document.getElementById('submit-jobfile').click()");
  ASSERT_TRUE(
      browser.wait_for("document.getElementById('jobfile-status').textContent.startsWith('submitted')", 20s))
      << browser.eval("document.getElementById('jobfile-status').textContent");
  ASSERT_TRUE(browser.wait_for(
      "[...document.querySelectorAll('#jobs tbody tr')].some(r => r.cells[1].textContent === 'job file')",
      10s));
  const std::string id = browser.eval("document.querySelector('#jobs tbody tr').dataset.job");
  const auto record = rig.ctl_json("show " + id);
  const auto model = fs::path(record["job"]["model"].get<std::string>());
  EXPECT_EQ(model.filename(), "tile.obj");
  EXPECT_EQ(model.parent_path().parent_path(), fs::weakly_canonical(uploads))
      << "the uploaded copy, beside the job file";
  browser.screenshot(artefacts / "dashboard-12-job-file.png");
  (void)rig.ctl("cancel " + id);  // the plan is not what this test is about

  // A bad job file: the daemon's own error, one line, and its upload removed at once.
  std::ofstream(files / "bad-job.json") << nlohmann::json{
      {"model", "tile.obj"},
      {"material", "unobtainium"},
      {"machine", "paper-former"}}.dump();
  browser.set_files("#job-file", {files / "bad-job.json", files / "tile.obj"});
  browser.eval("document.getElementById('submit-jobfile').click()");
  ASSERT_TRUE(browser.wait_for(
      "document.getElementById('jobfile-status').textContent.startsWith('bad-job.json: job.material')", 20s))
      << browser.eval("document.getElementById('jobfile-status').textContent");
  const std::string error = browser.eval("document.getElementById('jobfile-status').textContent");
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  EXPECT_NE(error.find("unobtainium"), std::string::npos) << error;
  browser.screenshot(artefacts / "dashboard-13-bad-job-file.png");
  // Not JSON at all: said by the page before anything is uploaded.
  std::ofstream(files / "broken.json") << "{\"model\": ";
  browser.set_files("#job-file", {files / "broken.json"});
  browser.eval("document.getElementById('submit-jobfile').click()");
  ASSERT_TRUE(browser.wait_for(
      "document.getElementById('jobfile-status').textContent.startsWith('broken.json: not JSON')", 10s))
      << browser.eval("document.getElementById('jobfile-status').textContent");

  std::vector<std::string> folders;
  for (int i = 0; i < 100; ++i) {
    folders.clear();
    for (const auto& entry : fs::directory_iterator(uploads)) {
      folders.push_back(entry.path().filename().string());
    }
    if (folders.size() == 1) {
      break;
    }
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_EQ(folders.size(), 1U) << "only the accepted job's upload stays";
  EXPECT_EQ(fs::path(folders[0]), model.parent_path().filename());
}
