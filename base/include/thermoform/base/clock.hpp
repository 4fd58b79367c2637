#pragma once
// The one clock family: every component that needs "now" takes a `const Clock&`, so drivers, the
// simulated former and the daemon's sequencer can share one time line, and tests can run minutes of
// machine time without sleeping.

#include <atomic>
#include <chrono>
#include <stdexcept>

namespace thermoform::base {

/// Durations and instants of the monotonic clock; every time in drivers and daemon is one of these.
using Duration = std::chrono::steady_clock::duration;
using TimePoint = std::chrono::steady_clock::time_point;

/// The source of "now" injected wherever time matters.
class Clock {
 public:
  using duration = Duration;
  using time_point = TimePoint;

  virtual ~Clock() = default;
  /// The current instant on this clock's monotonic time line (never jumps back). Thread-safe.
  [[nodiscard]] virtual TimePoint now() const = 0;
  /// How many seconds of this clock pass per real second: 1 on a real machine, more on an
  /// accelerated mock backend. A clock that only moves when told (VirtualClock) reports 1.
  [[nodiscard]] virtual double scale() const { return 1.0; }
};

/// The real monotonic clock (std::chrono::steady_clock).
class SteadyClock final : public Clock {
 public:
  [[nodiscard]] TimePoint now() const override { return std::chrono::steady_clock::now(); }
};

/// A clock that only moves when told to, for tests. Starts at an arbitrary fixed epoch (one hour, not
/// zero, so code that treats a zero time_point as "never" still works). Thread-safe: one thread may
/// advance while others read.
class VirtualClock final : public Clock {
 public:
  VirtualClock() = default;
  /// Starts at `start` instead of the default epoch.
  explicit VirtualClock(TimePoint start) : rep_(start.time_since_epoch().count()) {}

  [[nodiscard]] TimePoint now() const override { return TimePoint(Duration(rep_.load())); }
  /// Moves time forward by `step` (negative steps are ignored: the clock is monotonic).
  void advance(Duration step)
  {
    if (step.count() > 0) {
      rep_.fetch_add(step.count());
    }
  }
  /// Moves time forward to `instant` if it lies in the future; a past instant is ignored.
  void advance_to(TimePoint instant)
  {
    auto target = instant.time_since_epoch().count();
    auto current = rep_.load();
    while (current < target && !rep_.compare_exchange_weak(current, target)) {
    }
  }

 private:
  std::atomic<Duration::rep> rep_{std::chrono::duration_cast<Duration>(std::chrono::hours(1)).count()};
};

/// A clock that runs `scale` times faster than `base` from the moment it is made (mockdev's
/// --time-scale, thermoformd's time_scale): now = start + (base.now() - start) * scale, where start
/// is base.now() at construction. Both clocks read the same instant at that moment.
class ScaledClock final : public Clock {
 public:
  /// `base` must outlive this clock. Throws std::invalid_argument unless `scale` > 0.
  ScaledClock(const Clock& base, double scale) : base_(base), start_(base.now()), scale_(scale)
  {
    if (!(scale > 0.0)) {
      throw std::invalid_argument("time scale must be > 0");
    }
  }
  [[nodiscard]] TimePoint now() const override
  {
    auto real = base_.now() - start_;
    return start_ + std::chrono::duration_cast<Duration>(real * scale_);
  }
  /// This clock's speed relative to real time: its own factor times its base's.
  [[nodiscard]] double scale() const override { return scale_ * base_.scale(); }
  /// The duration on the base clock that corresponds to `simulated` on this clock.
  [[nodiscard]] Duration to_real(Duration simulated) const
  {
    return std::chrono::duration_cast<Duration>(simulated / scale_);
  }

 private:
  const Clock& base_;
  TimePoint start_;
  double scale_;
};

/// Seconds as a double, the unit of every `*_seconds` field.
[[nodiscard]] inline double to_seconds(Duration d)
{
  return std::chrono::duration<double>(d).count();
}
/// A Duration from seconds (rounded toward zero to the clock's resolution).
[[nodiscard]] inline Duration from_seconds(double seconds)
{
  return std::chrono::duration_cast<Duration>(std::chrono::duration<double>(seconds));
}

}  // namespace thermoform::base
