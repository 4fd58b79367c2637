// thermoformd tells systemd READY=1 once its socket listens, and WATCHDOG=1 from its loop.
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>

#include <cstdlib>
#include <cstring>

#include <gtest/gtest.h>

#include "support/machine_rig.hpp"

using namespace thermoform::daemon_core::testing;
using namespace std::chrono_literals;

namespace {

/// What the daemon sent to NOTIFY_SOCKET within `timeout`, concatenated.
std::string receive(int fd, std::chrono::milliseconds timeout)
{
  std::string all;
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 50) > 0) {
      char buffer[4096];
      const auto n = ::recv(fd, buffer, sizeof(buffer), 0);
      if (n > 0) {
        all.append(buffer, static_cast<std::size_t>(n));
        all += "\n";
      }
    }
  }
  return all;
}

}  // namespace

TEST(SdNotify, ReadyAfterListeningAndWatchdogFromTheLoop)
{
  MachineRig rig("sdnotify", 2.0, 1.0);
  if (!rig.binaries_exist()) {
    GTEST_SKIP() << "thermoformd or thermoformctl is not built in " THERMOFORM_BINARY_DIR
                    " (build the default target first)";
  }
  const auto notify_path = rig.dir / "notify";
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::strncpy(address.sun_path, notify_path.c_str(), sizeof(address.sun_path) - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)), 0);
  ASSERT_TRUE(rig.start_mockdev());
  ::setenv("NOTIFY_SOCKET", notify_path.c_str(), 1);
  ::setenv("WATCHDOG_USEC", "200000", 1);
  ::unsetenv("WATCHDOG_PID");  // unset: the watchdog is for whichever process reads it
  const bool started = rig.start_daemon();
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
  ASSERT_TRUE(started);
  const auto messages = receive(fd, 600ms);
  EXPECT_NE(messages.find("READY=1"), std::string::npos) << messages;
  EXPECT_TRUE(std::filesystem::exists(rig.socket())) << "READY only once the socket exists";
  // 200 ms watchdog: pets every 100 ms, so several in 600 ms.
  std::size_t pets = 0;
  for (auto at = messages.find("WATCHDOG=1"); at != std::string::npos;
       at = messages.find("WATCHDOG=1", at + 1)) {
    ++pets;
  }
  EXPECT_GE(pets, 3U) << messages;
  rig.daemon->stop(SIGTERM);
  EXPECT_NE(receive(fd, 300ms).find("STOPPING=1"), std::string::npos);
  ::close(fd);
}
