#include "atc/pipeline/loop_runner.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include <sys/mman.h>

#include "atc/common/error.h"

#include <sched.h>
#include <time.h>

namespace atc::pipeline {
namespace {

timespec ToTimespec(std::int64_t ns) {
  timespec ts{};
  ts.tv_sec = ns / 1000000000;
  ts.tv_nsec = ns % 1000000000;
  return ts;
}

std::int64_t NowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

}  // namespace

double MonotonicSeconds() noexcept { return 1e-9 * static_cast<double>(NowNs()); }

void LoopOptions::Validate() const {
  ATC_THROW_UNLESS(std::isfinite(period_s) && period_s >= 1e-5 && period_s <= 1.0,
                   "loop: field 'period_s' = " << period_s << " must be in [1e-5, 1]");
  ATC_THROW_UNLESS(std::isfinite(duration_s) && duration_s >= 0,
                   "loop: field 'duration_s' = " << duration_s << " must be >= 0");
  ATC_THROW_UNLESS(fifo_priority >= 1 && fifo_priority <= 99,
                   "loop: field 'fifo_priority' = " << fifo_priority << " must be in [1, 99]");
  ATC_THROW_UNLESS(max_consecutive_misses >= 1,
                   "loop: field 'max_consecutive_misses' must be >= 1");
}

double LoopStats::LatencyPercentileUs(double q) const {
  std::uint64_t total = 0;
  for (auto c : latency_histogram) total += c;
  if (total == 0) return 0.0;
  const double want = q * static_cast<double>(total);
  std::uint64_t acc = 0;
  for (std::size_t i = 0; i < latency_histogram.size(); ++i) {
    acc += latency_histogram[i];
    if (static_cast<double>(acc) >= want) return static_cast<double>(i);
  }
  return static_cast<double>(latency_histogram.size() - 1);
}

LoopRunner::LoopRunner(const LoopOptions& options) : options_(options) { options_.Validate(); }

void LoopRunner::LockMemory() {
  if (!options_.realtime || lock_tried_) return;
  lock_tried_ = true;
  memory_locked_ = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  if (!memory_locked_) lock_notice_ = std::string("mlockall failed (") + std::strerror(errno) + ")";
}

const LoopStats& LoopRunner::Run(const std::function<bool(double t_s)>& tick,
                                 const std::function<void(double t_s)>& on_safe_state) {
  stats_ = LoopStats{};
  stop_.store(false);
  if (options_.realtime) {
    LockMemory();
    stats_.memory_locked = memory_locked_;
    std::string notice = lock_notice_;
    sched_param sp{};
    sp.sched_priority = options_.fifo_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
      stats_.realtime_scheduling = true;
    } else {
      if (!notice.empty()) notice += "; ";
      notice += std::string("SCHED_FIFO not permitted (") + std::strerror(errno) + ")";
    }
    if (!notice.empty()) {
      stats_.notice = "atc: notice: running without real-time guarantees: " + notice +
                      " (needs CAP_SYS_NICE and CAP_IPC_LOCK or root)";
    }
  } else {
    stats_.notice = "atc: notice: real-time scheduling disabled by configuration";
  }

  const std::int64_t period_ns = static_cast<std::int64_t>(std::llround(options_.period_s * 1e9));
  const std::int64_t start = NowNs() + period_ns;
  const std::int64_t end =
      options_.duration_s > 0 ? start + static_cast<std::int64_t>(options_.duration_s * 1e9) : 0;
  std::int64_t target = start;
  std::int64_t last_wake = 0;
  std::uint64_t consecutive = 0;
  double latency_sum = 0, exec_sum = 0;
  stats_.latency_min_us = 1e300;
  stats_.period_min_us = 1e300;
  while (!stop_.load(std::memory_order_relaxed)) {
    if (end != 0 && target >= end) break;
    const timespec ts = ToTimespec(target);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      if (stop_.load(std::memory_order_relaxed)) break;
    }
    const std::int64_t wake = NowNs();
    const double latency_us = 1e-3 * static_cast<double>(wake - target);
    const bool keep_going = tick(1e-9 * static_cast<double>(target));
    const std::int64_t done = NowNs();
    const double exec_us = 1e-3 * static_cast<double>(done - wake);

    ++stats_.ticks;
    latency_sum += latency_us;
    exec_sum += exec_us;
    stats_.latency_min_us = std::min(stats_.latency_min_us, latency_us);
    stats_.latency_max_us = std::max(stats_.latency_max_us, latency_us);
    stats_.exec_max_us = std::max(stats_.exec_max_us, exec_us);
    const auto bin = static_cast<std::size_t>(std::clamp(latency_us, 0.0, 10000.0));
    ++stats_.latency_histogram[bin];
    if (last_wake != 0) {
      const double p = 1e-3 * static_cast<double>(wake - last_wake);
      stats_.period_min_us = std::min(stats_.period_min_us, p);
      stats_.period_max_us = std::max(stats_.period_max_us, p);
    }
    last_wake = wake;
    target += period_ns;
    if (done > target) {
      ++stats_.deadline_misses;
      ++consecutive;
      stats_.max_consecutive_misses = std::max(stats_.max_consecutive_misses, consecutive);
      if (options_.deadline_policy == DeadlinePolicy::kSafeState &&
          consecutive >= static_cast<std::uint64_t>(options_.max_consecutive_misses) &&
          on_safe_state) {
        on_safe_state(1e-9 * static_cast<double>(done));
      }
      // Skip the periods already lost instead of bursting to catch up.
      while (target < done) target += period_ns;
    } else {
      consecutive = 0;
    }
    if (!keep_going) break;
  }
  if (stats_.ticks > 0) {
    stats_.latency_mean_us = latency_sum / static_cast<double>(stats_.ticks);
    stats_.exec_mean_us = exec_sum / static_cast<double>(stats_.ticks);
  } else {
    stats_.latency_min_us = 0;
  }
  if (stats_.period_min_us > 1e299) stats_.period_min_us = 0;
  if (stats_.realtime_scheduling) {
    sched_param sp{};
    sched_setscheduler(0, SCHED_OTHER, &sp);
  }
  if (stats_.memory_locked) munlockall();
  return stats_;
}

}  // namespace atc::pipeline
