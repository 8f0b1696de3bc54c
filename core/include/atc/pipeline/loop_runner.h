#pragma once
/// @file
/// Fixed-period real-time loop: clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)
/// on absolute targets (no drift), SCHED_FIFO and mlockall when permitted (one
/// notice line when not), wake-up latency / execution-time statistics in the
/// IgH convention (latency = wake - target), and a deadline-miss policy.

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

namespace atc::pipeline {

/// What to do when a tick ends after the next period began.
enum class DeadlinePolicy : std::uint8_t {
  kCount = 0,      ///< Only count (a non-RT kernel misses now and then).
  kSafeState = 1,  ///< Call on_safe_state after max_consecutive_misses in a row.
};

struct LoopOptions {
  double period_s{1e-3};
  double duration_s{0.0};  ///< 0 = until stopped.
  bool realtime{true};     ///< Try SCHED_FIFO + mlockall.
  int fifo_priority{80};
  DeadlinePolicy deadline_policy{DeadlinePolicy::kSafeState};
  int max_consecutive_misses{5};
  /// @throws atc::Error naming the field.
  void Validate() const;
};

/// Latency statistics with a fixed histogram (no allocation while running).
struct LoopStats {
  std::uint64_t ticks{0};
  std::uint64_t deadline_misses{0};
  std::uint64_t max_consecutive_misses{0};
  double latency_min_us{0}, latency_max_us{0}, latency_mean_us{0};
  double exec_max_us{0}, exec_mean_us{0};
  double period_min_us{0}, period_max_us{0};
  /// Percentile of the wake-up latency from the 1-us histogram (0..10 ms).
  double LatencyPercentileUs(double q) const;
  std::array<std::uint32_t, 10001> latency_histogram{};  ///< 1-us bins, last = overflow.
  bool realtime_scheduling{false};
  bool memory_locked{false};
  std::string notice;  ///< Why real-time was not available (empty when it was).
};

/// Runs `tick(t_s)` every period until it returns false, duration elapses or
/// Stop() is called. t_s is the CLOCK_MONOTONIC target time of the tick.
class LoopRunner {
 public:
  explicit LoopRunner(const LoopOptions& options);
  /// Blocks. `on_safe_state` (optional) is called by the deadline policy.
  const LoopStats& Run(const std::function<bool(double t_s)>& tick,
                       const std::function<void(double t_s)>& on_safe_state = {});
  /// Locks the process's memory now (mlockall, when options.realtime) rather
  /// than at the start of Run(), which then only sets the scheduling. Locking
  /// faults in every mapped page (atc maps about 100 MB of libraries) while
  /// nothing polls the bus: in the QEMU test that gap outlasted the drives'
  /// 80 ms consumer heartbeat. A caller whose drives supervise its heartbeat
  /// locks before it enables them. Idempotent; the outcome shows in Run()'s
  /// stats.
  void LockMemory();
  /// Thread- and signal-safe.
  void Stop() noexcept { stop_.store(true, std::memory_order_relaxed); }
  const LoopStats& stats() const { return stats_; }

 private:
  LoopOptions options_;
  LoopStats stats_;
  std::atomic<bool> stop_{false};
  bool lock_tried_{false};
  bool memory_locked_{false};
  std::string lock_notice_;  ///< Why mlockall failed (empty when it did not).
};

/// Seconds on CLOCK_MONOTONIC (the loop clock).
double MonotonicSeconds() noexcept;

}  // namespace atc::pipeline
