#include "thermoform/daemon_core/machine_loop.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <exception>

namespace thermoform::daemon_core {

using Steady = std::chrono::steady_clock;

namespace {

double ms_between(Steady::time_point from, Steady::time_point to)
{
  return std::chrono::duration<double, std::milli>(to - from).count();
}

}  // namespace

MachineLoop::MachineLoop(MachinePort& port, const base::Clock& clock, ClipLimits clip, FormingEvents events,
                         double prompt_timeout_seconds, double scan_period_ms, PostToLoop post_to_loop,
                         std::function<void(FormingController&)> after_scan)
    : port_(port),
      clock_(clock),
      scan_period_ms_(scan_period_ms),
      post_to_loop_(std::move(post_to_loop)),
      after_scan_(std::move(after_scan)),
      controller_(
          port_, clock_, clip,
          [this, events = std::move(events)]() mutable {
            // The prompt is part of the snapshot: keep it beside the controller's state.
            auto prompt = std::move(events.prompt);
            events.prompt = [this, prompt](const std::string& job, const std::string& step,
                                           const std::string& text, std::optional<base::TimePoint> deadline) {
              prompt_ = MachinePrompt{job, step, text, deadline};
              if (prompt) {
                prompt(job, step, text, deadline);
              }
            };
            auto step_changed = std::move(events.step_changed);
            events.step_changed = [this, step_changed](const std::string& job, FormingStep step) {
              if (step == FormingStep::idle) {
                prompt_.reset();
              }
              if (step_changed) {
                step_changed(job, step);
              }
            };
            return events;
          }(),
          prompt_timeout_seconds),
      snapshot_(std::make_shared<const MachineSnapshot>())
{
  deviation_ms_.reserve(timing_window);
  scan_ms_.reserve(timing_window);
  port_.set_scan_interrupt(&estop_waiting_);
}

MachineLoop::~MachineLoop()
{
  stop("daemon shutting down");
  port_.set_scan_interrupt(nullptr);
}

void MachineLoop::start()
{
  if (running_) {
    return;
  }
  controller_.drive_safe();
  scan();
  publish_and_flush();
  {
    std::lock_guard lock(queue_mutex_);
    stopping_ = false;
  }
  running_ = true;
  thread_ = std::thread([this] { run(); });
}

void MachineLoop::stop(const std::string& reason)
{
  if (!running_) {
    return;
  }
  {
    std::lock_guard lock(queue_mutex_);
    stopping_ = true;
    commands_.clear();
    estops_.clear();
    estop_waiting_ = false;
  }
  wake_.notify_all();
  thread_.join();
  running_ = false;
  // The thread is gone: the controller is this thread's now.
  if (controller_.step() != FormingStep::idle) {
    controller_.fault(reason);
  }
  controller_.drive_safe();
  publish_and_flush();
}

void MachineLoop::estop(const std::string& reason, std::function<void(FormingController&)> then)
{
  {
    std::lock_guard lock(queue_mutex_);
    estops_.emplace_back(reason, std::move(then));
    estop_waiting_ = true;
  }
  wake_.notify_one();
}

void MachineLoop::submit(Command command)
{
  {
    std::lock_guard lock(queue_mutex_);
    commands_.push_back(std::move(command));
  }
  wake_.notify_one();
}

void MachineLoop::then_on_loop(std::function<void()> fn)
{
  staged_.push_back(std::move(fn));
}

std::shared_ptr<const MachineSnapshot> MachineLoop::snapshot() const
{
  std::lock_guard lock(snapshot_mutex_);
  return snapshot_;
}

Steady::time_point MachineLoop::real_time_of(base::TimePoint at) const
{
  const auto left = at - clock_.now();
  return Steady::now() +
         std::chrono::duration_cast<Steady::duration>(
             std::chrono::duration<double, std::nano>(static_cast<double>(left.count()) / clock_.scale()));
}

void MachineLoop::run()
{
  const auto period = std::chrono::duration_cast<Steady::duration>(
      std::chrono::duration<double, std::milli>(scan_period_ms_));
  auto next_scan = Steady::now() + period;
  std::unique_lock lock(queue_mutex_);
  while (!stopping_) {
    // The e-stop first, then the commands in order, then the scan: nothing waits behind more than
    // the one step running when it arrived.
    if (!estops_.empty()) {
      auto [reason, then] = std::move(estops_.front());
      estops_.pop_front();
      estop_waiting_ = !estops_.empty();
      lock.unlock();
      controller_.fault(reason);
      if (then) {
        then(controller_);
      }
      publish_and_flush();
      lock.lock();
      continue;
    }
    if (!commands_.empty()) {
      auto command = std::move(commands_.front());
      commands_.pop_front();
      lock.unlock();
      try {
        command(controller_);
      } catch (const std::exception& e) {
        spdlog::critical("internal error in a machine command: {}", e.what());
        controller_.fault(fmt::format("internal error: {}", e.what()));
      }
      publish_and_flush();
      lock.lock();
      continue;
    }
    auto wake = next_scan;
    // Wake exactly at the end of a timed step, so heat time does not depend on the scan phase. A
    // deadline the last scan already saw is the regular scans' business (no busy loop on it).
    if (auto deadline = controller_.next_deadline(); deadline && *deadline > last_scan_at_) {
      wake = std::min(wake, real_time_of(*deadline));
    }
    const auto now = Steady::now();
    if (now < wake) {
      wake_.wait_until(lock, wake);
      continue;
    }
    lock.unlock();
    const bool regular = now >= next_scan;
    scan();
    const auto done = Steady::now();
    if (regular) {
      record_timing(ms_between(next_scan, now), ms_between(now, done));
      next_scan += period;
      if (next_scan <= done) {
        next_scan = done + period;  // overran: start a fresh period rather than a burst of scans
      }
    }
    publish_and_flush();
    lock.lock();
  }
}

void MachineLoop::scan()
{
  const auto started = clock_.now();
  try {
    // A heat or hold that ends now ends before the scan, not after its wire time.
    controller_.act_on_deadline();
    controller_.tick();
    if (after_scan_) {
      after_scan_(controller_);
    }
  } catch (const std::exception& e) {
    // An unexpected error stops the machine safely (Klipper's invoke_shutdown).
    spdlog::critical("internal error in the machine loop: {}", e.what());
    controller_.fault(fmt::format("internal error: {}", e.what()));
  }
  last_scan_at_ = started;
  ++scans_;
}

void MachineLoop::publish_and_flush()
{
  auto s = std::make_shared<MachineSnapshot>();
  s->faulted = controller_.faulted();
  s->fault_reason = controller_.fault_reason();
  s->step = controller_.step();
  s->job_id = controller_.job_id();
  s->heater_commanded = controller_.heater_commanded();
  s->pump_commanded = controller_.pump_commanded();
  s->heater_cap_seconds = controller_.supervisor().cap_seconds();
  s->inputs = controller_.last_inputs();
  if (controller_.remaining_seconds()) {
    s->timed_step_end = controller_.next_deadline();
  }
  s->prompt = prompt_;
  s->scans = scans_;
  {
    std::lock_guard lock(snapshot_mutex_);
    snapshot_ = std::move(s);
  }
  if (!staged_.empty()) {
    post_to_loop_([staged = std::move(staged_)] {
      for (const auto& fn : staged) {
        fn();
      }
    });
    staged_.clear();
  }
}

void MachineLoop::record_timing(double deviation_ms, double scan_ms)
{
  std::lock_guard lock(timing_mutex_);
  if (deviation_ms_.size() < timing_window) {
    deviation_ms_.push_back(deviation_ms);
    scan_ms_.push_back(scan_ms);
  } else {
    deviation_ms_[timing_next_] = deviation_ms;
    scan_ms_[timing_next_] = scan_ms;
  }
  timing_next_ = (timing_next_ + 1) % timing_window;
  ++timed_scans_;
}

ScanTiming MachineLoop::scan_timing() const
{
  std::vector<double> deviation;
  std::vector<double> scan;
  ScanTiming t;
  {
    std::lock_guard lock(timing_mutex_);
    deviation = deviation_ms_;
    scan = scan_ms_;
    t.scans = timed_scans_;
  }
  t.period_ms = scan_period_ms_;
  t.window = deviation.size();
  if (deviation.empty()) {
    return t;
  }
  auto pct = [](std::vector<double>& v, double p) {
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
  };
  t.p50_deviation_ms = pct(deviation, 0.5);
  t.p99_deviation_ms = pct(deviation, 0.99);
  t.max_deviation_ms = deviation.back();
  t.p99_scan_ms = pct(scan, 0.99);
  t.max_scan_ms = scan.back();
  return t;
}

}  // namespace thermoform::daemon_core
