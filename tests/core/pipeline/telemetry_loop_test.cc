// Telemetry ring, writer/reader round trip, and the loop runner.
#include <atomic>
#include <cmath>
#include <filesystem>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/pipeline/loop_runner.h"
#include "atc/pipeline/telemetry.h"

#include "utils/alloc_counter.h"

namespace atc::pipeline {
namespace {

namespace fs = std::filesystem;

TEST(SpscRing, OrderAndOverflowAcrossThreads) {
  static SpscRing<int, 1024> ring;
  constexpr int kCount = 200000;
  std::thread producer([] {
    for (int i = 0; i < kCount;) {
      if (ring.TryPush(i)) ++i;
    }
  });
  int expected = 0;
  while (expected < kCount) {
    int v;
    if (ring.TryPop(&v)) {
      ASSERT_EQ(v, expected);
      ++expected;
    }
  }
  producer.join();
  SpscRing<int, 4> small;
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(small.TryPush(i));
  EXPECT_FALSE(small.TryPush(9));
  EXPECT_EQ(small.dropped(), 1u);
}

TEST(Telemetry, WriterReaderRoundTripAndPushNoAlloc) {
  const fs::path dir = fs::temp_directory_path() / "atc_telemetry_test";
  fs::remove_all(dir);
  const fs::path path = dir / "run.atctlm";
  {
    TelemetryWriter writer(path);
    TelemetryRecord r;
    atc::testing::AllocationCounter counter;
    for (int i = 0; i < 5000; ++i) {
      r.t_s = i * 1e-3;
      r.home_K[2] = std::sin(i * 1e-2);
      r.safe_cause = static_cast<std::uint8_t>(i % 3);
      while (!writer.Push(r)) std::this_thread::yield();
    }
    EXPECT_EQ(counter.count(), 0u);
    EXPECT_TRUE(fs::exists(path.string() + ".partial"));  // Streams to .partial ...
    writer.Stop();
  }
  EXPECT_TRUE(fs::exists(path));  // ... and renames when complete.
  EXPECT_FALSE(fs::exists(path.string() + ".partial"));
  const auto records = ReadTelemetry(path);
  ASSERT_EQ(records.size(), 5000u);
  EXPECT_DOUBLE_EQ(records[1234].t_s, 1.234);
  EXPECT_DOUBLE_EQ(records[1234].home_K[2], std::sin(12.34));
  EXPECT_EQ(records[1234].safe_cause, 1234 % 3);
  WriteTelemetryCsv(records, dir / "run.csv");
  const std::string csv = ReadFileToString(dir / "run.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), TelemetryFieldList());
  // A truncated file (crash) still reads its complete records.
  std::string bytes = ReadFileToString(path);
  bytes.resize(bytes.size() - sizeof(TelemetryRecord) / 2);
  WriteFileAtomically(dir / "cut.atctlm", bytes);
  EXPECT_EQ(ReadTelemetry(dir / "cut.atctlm").size(), 4999u);
  WriteFileAtomically(dir / "bad.atctlm", "not telemetry at all");
  EXPECT_THROW(ReadTelemetry(dir / "bad.atctlm"), Error);
  fs::remove_all(dir);
}

// A symbolic link at the telemetry path (or its .partial) is refused, and
// the file the link points at is left untouched; the file written is neither
// world-readable nor world-writable; a leftover .partial is replaced.
TEST(Telemetry, RefusesSymlinksAndCreatesAPrivateFile) {
  const fs::path dir = fs::temp_directory_path() / "atc_telemetry_symlink_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path victim = dir / "victim.txt";
  WriteFileAtomically(victim, "precious");
  const fs::path path = dir / "run.atctlm";
  auto error_of = [](const fs::path& p) -> std::string {
    try {
      TelemetryWriter writer(p);
    } catch (const Error& e) {
      return e.what();
    }
    return "(no error)";
  };
  fs::create_symlink(victim, path.string() + ".partial");
  EXPECT_THAT(error_of(path), ::testing::HasSubstr("run.atctlm.partial: is a symbolic link"));
  fs::remove(path.string() + ".partial");
  fs::create_symlink(victim, path);
  EXPECT_THAT(error_of(path), ::testing::HasSubstr("run.atctlm: is a symbolic link"));
  fs::remove(path);
  EXPECT_EQ(ReadFileToString(victim), "precious");

  WriteFileAtomically(path.string() + ".partial", "leftover of a killed run");
  {
    TelemetryWriter writer(path);
    TelemetryRecord r;
    r.t_s = 0.5;
    while (!writer.Push(r)) std::this_thread::yield();
    writer.Stop();
  }
  const auto records = ReadTelemetry(path);
  ASSERT_EQ(records.size(), 1u);
  EXPECT_EQ(records[0].t_s, 0.5);
  const fs::perms p = fs::status(path).permissions();
  EXPECT_EQ(p & (fs::perms::others_read | fs::perms::others_write | fs::perms::group_write),
            fs::perms::none);
  fs::remove_all(dir);
}

TEST(LoopRunner, RunsAtThePeriodAndCountsStatistics) {
  LoopOptions o;
  o.period_s = 1e-3;
  o.duration_s = 0.2;
  o.realtime = false;
  LoopRunner runner(o);
  int ticks = 0;
  double last = 0;
  bool monotone = true;
  const auto& stats = runner.Run([&](double t) {
    monotone = monotone && t > last;
    last = t;
    ++ticks;
    return true;
  });
  EXPECT_TRUE(monotone);
  // Absolute targets: about duration / period ticks, fewer only by skipped periods.
  EXPECT_GE(ticks + static_cast<int>(stats.deadline_misses), 150);
  EXPECT_LE(ticks, 201);
  EXPECT_EQ(stats.ticks, static_cast<std::uint64_t>(ticks));
  EXPECT_GE(stats.latency_max_us, stats.latency_min_us);
  EXPECT_FALSE(stats.notice.empty());  // Real-time disabled: a one-line notice.
}

TEST(LoopRunner, DeadlinePolicyCallsSafeStateAndStopWorks) {
  LoopOptions o;
  o.period_s = 1e-3;
  o.realtime = false;
  o.max_consecutive_misses = 2;
  LoopRunner runner(o);
  int safe_calls = 0, ticks = 0;
  runner.Run(
      [&](double) {
        std::this_thread::sleep_for(std::chrono::microseconds(2500));  // Always late.
        if (++ticks == 10) runner.Stop();
        return true;
      },
      [&](double) { ++safe_calls; });
  EXPECT_EQ(ticks, 10);
  EXPECT_GE(runner.stats().deadline_misses, 9u);
  EXPECT_GE(safe_calls, 8);
}

TEST(LoopRunner, RejectsBadOptions) {
  LoopOptions o;
  o.period_s = 0;
  EXPECT_THROW(LoopRunner{o}, Error);
}

}  // namespace
}  // namespace atc::pipeline
