#pragma once
// The machine loop on its own thread (LinuxCNC's HAL thread, Klipper's timing work apart from its
// API): it owns the FormingController and the MachinePort, scans at scan_period_ms, wakes exactly at
// the sequencer's deadlines, and takes commands from other threads through a queue whose lock is
// held only to push or pop, never across a bus transaction. Everything the rest of the daemon reads
// of the machine is the snapshot published after each scan and each command.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "thermoform/base/clock.hpp"
#include "thermoform/daemon_core/forming.hpp"
#include "thermoform/daemon_core/machine_port.hpp"

namespace thermoform::daemon_core {

/// A prompt the operator has to answer (operator.confirm).
struct MachinePrompt {
  std::string job_id;
  std::string step;
  std::string text;
  std::optional<base::TimePoint> deadline;  ///< on the loop's clock; nullopt = none
};

/// The machine as of the latest scan or command (immutable once published).
struct MachineSnapshot {
  bool faulted = false;
  std::string fault_reason;
  FormingStep step = FormingStep::idle;
  std::string job_id;  ///< "" when idle
  bool heater_commanded = false;
  bool pump_commanded = false;
  double heater_cap_seconds = 0.0;
  MachineInputs inputs;
  /// End of the running timed step (heating, transfer, vacuum) on the loop's clock, for the seconds left.
  std::optional<base::TimePoint> timed_step_end;
  std::optional<MachinePrompt> prompt;
  std::uint64_t scans = 0;  ///< scans done since start
};

/// The scan period as it ran: how far each regular scan started from its planned instant.
struct ScanTiming {
  std::uint64_t scans = 0;
  double period_ms = 0.0;         ///< configured
  double p50_deviation_ms = 0.0;  ///< over the last `window` regular scans (not the deadline wakes)
  double p99_deviation_ms = 0.0;
  double max_deviation_ms = 0.0;
  double p99_scan_ms = 0.0;  ///< duration of one scan (the bus transactions), p99 over the window
  double max_scan_ms = 0.0;
  std::size_t window = 0;
};

class MachineLoop {
 public:
  /// Runs on the machine thread with its controller; may call then_on_loop().
  using Command = std::function<void(FormingController&)>;
  /// Hands a closure to the event loop (thread-safe, never blocks on the machine).
  using PostToLoop = std::function<void(std::function<void()>)>;

  /// `events` run on the machine thread (inside a scan or a command): they must not block; what they
  /// do on the event loop they stage with then_on_loop(). `after_scan` likewise, after each scan.
  /// `clock` must outlive the loop; a scaled clock's deadlines are converted to real time.
  MachineLoop(MachinePort& port, const base::Clock& clock, ClipLimits clip, FormingEvents events,
              double prompt_timeout_seconds, double scan_period_ms, PostToLoop post_to_loop,
              std::function<void(FormingController&)> after_scan = {});
  ~MachineLoop();
  MachineLoop(const MachineLoop&) = delete;
  MachineLoop& operator=(const MachineLoop&) = delete;

  /// On the calling thread: outputs safe and the first scan; then starts the machine thread.
  void start();
  /// Stops and joins the machine thread; then on the calling thread: a running job fails with
  /// `reason`, outputs safe. Queued commands are dropped (their replies never come). Idempotent.
  void stop(const std::string& reason);

  /// The software e-stop: taken before any queued command and before the next scan, and a scan on the
  /// wire gives up at its next bus transaction (MachinePort::set_scan_interrupt), so it waits for at
  /// most one transaction (or the command running). `then` runs on the machine thread after the
  /// outputs are off and the latch is set. Thread-safe.
  void estop(const std::string& reason, std::function<void(FormingController&)> then = {});
  /// Queues `command` (FIFO, after any e-stop). Thread-safe, never waits for the bus.
  void submit(Command command);
  /// Machine thread only (inside a command, an event or after_scan): runs `fn` on the event loop once
  /// the snapshot of the current step is published, in the order staged.
  void then_on_loop(std::function<void()> fn);

  /// The latest published snapshot. Thread-safe; costs one lock and a shared_ptr copy.
  [[nodiscard]] std::shared_ptr<const MachineSnapshot> snapshot() const;
  /// Scan period deviation and scan duration statistics. Thread-safe.
  [[nodiscard]] ScanTiming scan_timing() const;
  [[nodiscard]] double scan_period_ms() const noexcept { return scan_period_ms_; }

 private:
  void run();
  void scan();
  void publish_and_flush();
  void record_timing(double deviation_ms, double scan_ms);
  [[nodiscard]] std::chrono::steady_clock::time_point real_time_of(base::TimePoint at) const;

  MachinePort& port_;
  const base::Clock& clock_;
  double scan_period_ms_;
  PostToLoop post_to_loop_;
  std::function<void(FormingController&)> after_scan_;
  FormingController controller_;
  // Machine thread only.
  std::optional<MachinePrompt> prompt_;
  std::vector<std::function<void()>> staged_;
  std::uint64_t scans_ = 0;
  base::TimePoint last_scan_at_{};

  mutable std::mutex queue_mutex_;  ///< guards the queue and stopping_, held only to push or pop
  std::condition_variable wake_;
  std::deque<Command> commands_;
  std::deque<std::pair<std::string, std::function<void(FormingController&)>>> estops_;
  bool stopping_ = false;
  std::atomic<bool> estop_waiting_{false};  ///< the port's scan interrupt: an e-stop is queued

  mutable std::mutex snapshot_mutex_;
  std::shared_ptr<const MachineSnapshot> snapshot_;

  mutable std::mutex timing_mutex_;
  std::vector<double> deviation_ms_;  ///< ring of the last timing_window regular scans
  std::vector<double> scan_ms_;
  std::size_t timing_next_ = 0;
  std::uint64_t timed_scans_ = 0;
  static constexpr std::size_t timing_window = 10000;

  bool running_ = false;
  std::thread thread_;
};

}  // namespace thermoform::daemon_core
