// Telemetry ring, writer/reader round trip, and the loop runner.
#include <atomic>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/mman.h>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/pipeline/loop_runner.h"
#include "atc/pipeline/telemetry.h"

#include "utils/alloc_counter.h"
#include "utils/cli_runner.h"  // ATC_TEST_SANITIZED
#include "utils/error_of.h"
#include <pthread.h>

namespace atc::pipeline {
namespace {

namespace fs = std::filesystem;
using ::atc::testing::ErrorOf;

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

// Version 2 records the actual spindle state (a former pad byte); files of
// version 1 still read, with the state "not recorded" rather than "off".
TEST(Telemetry, SpindleStateRoundTripAndVersion1FilesStillRead) {
  const fs::path dir = fs::temp_directory_path() / "atc_telemetry_v1_test";
  fs::remove_all(dir);
  const fs::path path = dir / "run.atctlm";
  {
    TelemetryWriter writer(path);
    TelemetryRecord r;
    for (int i = 0; i < 4; ++i) {
      r.t_s = i * 1e-3;
      r.powered = 1;
      r.spindle_on = i % 2;
      ASSERT_TRUE(writer.Push(r));
    }
    writer.Stop();
  }
  const auto records = ReadTelemetry(path);
  ASSERT_EQ(records.size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(records[static_cast<std::size_t>(i)].spindle_on, i % 2);
  WriteTelemetryCsv(records, dir / "run.csv");
  const std::string csv = ReadFileToString(dir / "run.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            std::string(TelemetryFieldListV1()) + ",spindle_on,sam_state");
  EXPECT_NE(csv.find(",1,0,0\n"), std::string::npos);  // powered 1, spindle_on 0, SAM inactive.
  // A version 1 file: the same records under the old header (version 1, old field list).
  const std::string v2 = ReadFileToString(path);
  const std::string fields1 = TelemetryFieldListV1();
  const std::string fields2 = TelemetryFieldList();
  // A version 2 file: no sam_state (its pad byte, 0), read as inactive.
  {
    const std::string fields_v2 = TelemetryFieldListV2();
    const std::uint32_t header2[3] = {2, static_cast<std::uint32_t>(sizeof(TelemetryRecord)),
                                      static_cast<std::uint32_t>(fields_v2.size())};
    WriteFileAtomically(dir / "v2.atctlm",
                        v2.substr(0, 8) +
                            std::string(reinterpret_cast<const char*>(header2), sizeof(header2)) +
                            fields_v2 + v2.substr(20 + fields2.size()));
    const auto from_v2 = ReadTelemetry(dir / "v2.atctlm");
    ASSERT_EQ(from_v2.size(), 4u);
    for (int i = 0; i < 4; ++i) {
      EXPECT_EQ(from_v2[static_cast<std::size_t>(i)].spindle_on, i % 2);
      EXPECT_EQ(from_v2[static_cast<std::size_t>(i)].sam_state, 0);
    }
  }
  std::string v1 = v2.substr(0, 8);
  const std::uint32_t header[3] = {1, static_cast<std::uint32_t>(sizeof(TelemetryRecord)),
                                   static_cast<std::uint32_t>(fields1.size())};
  v1.append(reinterpret_cast<const char*>(header), sizeof(header));
  v1 += fields1;
  std::string body = v2.substr(20 + fields2.size());
  for (std::size_t k = 0; k < 4; ++k) {
    body[k * sizeof(TelemetryRecord) + offsetof(TelemetryRecord, spindle_on)] = 0;  // Pad byte.
  }
  v1 += body;
  WriteFileAtomically(dir / "v1.atctlm", v1);
  const auto old = ReadTelemetry(dir / "v1.atctlm");
  ASSERT_EQ(old.size(), 4u);
  for (const TelemetryRecord& r : old) EXPECT_EQ(r.spindle_on, kSpindleStateNotRecorded);
  EXPECT_DOUBLE_EQ(old[3].t_s, 3e-3);
  WriteTelemetryCsv(old, dir / "v1.csv");
  EXPECT_NE(ReadFileToString(dir / "v1.csv").find(",1,,0\n"), std::string::npos);  // Empty cell.
  // Any other version is refused, naming the file and the versions read.
  const std::uint32_t header4[3] = {4, header[1], static_cast<std::uint32_t>(fields2.size())};
  WriteFileAtomically(dir / "v4.atctlm",
                      v2.substr(0, 8) +
                          std::string(reinterpret_cast<const char*>(header4), sizeof(header4)) +
                          v2.substr(20));
  EXPECT_THAT(ErrorOf([&] { ReadTelemetry(dir / "v4.atctlm"); }),
              ::testing::HasSubstr("v4.atctlm: unsupported telemetry version 4 "
                                   "(expected 1 to 3)"));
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
  const auto error_of = [](const fs::path& p) {
    return ErrorOf([&] { const auto writer = std::make_unique<TelemetryWriter>(p); });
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
    const auto writer = std::make_unique<TelemetryWriter>(path);
    TelemetryRecord r;
    r.t_s = 0.5;
    while (!writer->Push(r)) std::this_thread::yield();
    writer->Stop();
  }
  const auto records = ReadTelemetry(path);
  ASSERT_EQ(records.size(), 1u);
  EXPECT_EQ(records[0].t_s, 0.5);
  const fs::perms p = fs::status(path).permissions();
  EXPECT_EQ(p & (fs::perms::others_read | fs::perms::others_write | fs::perms::group_write),
            fs::perms::none);
  fs::remove_all(dir);
}

// Each cell of a row sits under the header field naming it: a record whose
// fields all differ, read back by name (the oracle is the field list itself).
TEST(Telemetry, RowCellsMatchTheFieldList) {
  TelemetryRecord r;
  r.t_s = 0.5;
  for (int k = 0; k < 3; ++k) {
    r.home_K[k] = 1 + k;
    r.target_K[k] = 11 + k;
    r.actual_K[k] = 21 + k;
    r.q_cmd[k] = 31 + k;
    r.q_meas[k] = 41 + k;
  }
  r.spindle_rpm = 60000;
  r.margin_mm = 0.125;
  r.following_error_mm = 1e-7;
  r.tracker_age_s = 0.003;
  r.exec_us = 12.75;
  r.faults = 70000;
  r.mode = 2;
  r.bc_status = 3;
  r.safe_cause = 4;
  r.phases = 5;
  r.contacts = 6;
  r.powered = 1;
  r.spindle_on = 0;
  r.sam_state = 3;
  const auto split = [](const std::string& line) {
    std::vector<std::string> cells(1);
    for (char c : line) {
      if (c == ',') {
        cells.emplace_back();
      } else {
        cells.back() += c;
      }
    }
    return cells;
  };
  std::string row;
  AppendTelemetryRow(r, &row);
  const std::vector<std::string> names = split(TelemetryFieldList());
  const std::vector<std::string> cells = split(row);
  ASSERT_EQ(cells.size(), names.size()) << row;
  const auto cell = [&](const std::string& name) {
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (names[i] == name) return cells[i];
    }
    return "(no field " + name + ")";
  };
  EXPECT_EQ(cell("t_s"), "0.5");
  EXPECT_EQ(cell("home_x_mm"), "1");
  EXPECT_EQ(cell("target_y_mm"), "12");
  EXPECT_EQ(cell("actual_z_mm"), "23");
  EXPECT_EQ(cell("q_cmd_0"), "31");
  EXPECT_EQ(cell("q_meas_2"), "43");
  EXPECT_EQ(cell("spindle_rpm"), "60000");
  EXPECT_EQ(cell("margin_mm"), "0.125");
  EXPECT_EQ(cell("following_error_mm"), "1e-07");
  EXPECT_EQ(cell("tracker_age_s"), "0.003");
  EXPECT_EQ(cell("exec_us"), "12.75");
  EXPECT_EQ(cell("faults"), "70000");
  EXPECT_EQ(cell("mode"), "2");
  EXPECT_EQ(cell("bc_status"), "3");
  EXPECT_EQ(cell("safe_cause"), "4");
  EXPECT_EQ(cell("phases"), "5");
  EXPECT_EQ(cell("contacts"), "6");
  EXPECT_EQ(cell("powered"), "1");
  EXPECT_EQ(cell("spindle_on"), "0");
  EXPECT_EQ(cell("sam_state"), "3");
  r.spindle_on = kSpindleStateNotRecorded;
  row.clear();
  AppendTelemetryRow(r, &row);
  EXPECT_EQ(row.substr(row.size() - 5), ",1,,3");  // powered 1, spindle_on empty, SAM milling.
}

struct SmallStackRun {
  fs::path path;
  int records{0};
  std::string error;
};

void* WriteOnThisStack(void* arg) {
  auto* run = static_cast<SmallStackRun*>(arg);
  try {
    TelemetryWriter writer(run->path);
    TelemetryRecord r;
    for (int i = 0; i < run->records; ++i) {
      r.t_s = i * 1e-3;
      r.q_cmd[1] = 0.25 * i;
      while (!writer.Push(r)) std::this_thread::yield();
    }
    writer.Stop();
  } catch (const std::exception& e) {
    run->error = e.what();
  }
  return nullptr;
}

// A thread with a small stack (a real-time loop's may be) constructs its
// writer on that stack: the ring of kRingCapacity records must not live
// there. The guard below the stack is larger than the ring, so a writer that
// held its ring by value would fault here rather than write over whatever
// mapping lies below the stack.
TEST(Telemetry, WriterOnASmallThreadStack) {
  constexpr std::size_t kStackBytes = 256 * 1024;
  constexpr std::size_t kRingBytes = TelemetryWriter::kRingCapacity * sizeof(TelemetryRecord);
  constexpr std::size_t kGuardBytes = 16 * 1024 * 1024;
  static_assert(kRingBytes > 4 * kStackBytes && kRingBytes < kGuardBytes);
  const fs::path dir = fs::temp_directory_path() / "atc_telemetry_small_stack_test";
  fs::remove_all(dir);
  // More records than the ring holds: the drain thread empties it meanwhile.
  SmallStackRun run{
      dir / "run.atctlm", static_cast<int>(TelemetryWriter::kRingCapacity) + 5000, {}};
  pthread_attr_t attr;
  ASSERT_EQ(pthread_attr_init(&attr), 0);
  ASSERT_EQ(pthread_attr_setstacksize(&attr, kStackBytes), 0);
  ASSERT_EQ(pthread_attr_setguardsize(&attr, kGuardBytes), 0);
  pthread_t thread;
  ASSERT_EQ(pthread_create(&thread, &attr, &WriteOnThisStack, &run), 0);
  ASSERT_EQ(pthread_join(thread, nullptr), 0);
  pthread_attr_destroy(&attr);
  EXPECT_EQ(run.error, "");
  const auto records = ReadTelemetry(run.path);
  ASSERT_EQ(records.size(), static_cast<std::size_t>(run.records));
  for (std::size_t i = 0; i < records.size(); ++i) {
    ASSERT_EQ(records[i].q_cmd[1], 0.25 * static_cast<double>(i)) << i;
  }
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

#if !defined(ATC_TEST_SANITIZED)
// Locked memory of this process in kB, from the kernel's own count.
long LockedKb() {
  std::istringstream status(ReadFileToString("/proc/self/status"));
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmLck:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}
#endif

// LockMemory locks at once (the kernel's VmLck says so), before Run, and Run
// reports that outcome; without realtime it locks nothing.
TEST(LoopRunner, LockMemoryLocksBeforeRunAndRunReportsIt) {
#if defined(ATC_TEST_SANITIZED)
  GTEST_SKIP() << "mlockall would try to lock ASan's shadow memory";
#else
  LoopOptions off;
  off.realtime = false;
  LoopRunner plain(off);
  plain.LockMemory();
  EXPECT_EQ(LockedKb(), 0);

  LoopOptions o;
  o.period_s = 1e-3;
  o.duration_s = 0.003;
  LoopRunner runner(o);
  runner.LockMemory();
  const long locked_kb = LockedKb();
  runner.LockMemory();  // Idempotent.
  const LoopStats& stats = runner.Run([](double) { return true; });
  munlockall();  // Leave the test process as it was.
  EXPECT_EQ(stats.memory_locked, locked_kb > 0) << locked_kb << " kB locked";
  if (!stats.memory_locked) {
    EXPECT_THAT(stats.notice, ::testing::HasSubstr("mlockall failed"));
  }
#endif
}

TEST(LoopRunner, RejectsBadOptions) {
  LoopOptions o;
  o.period_s = 0;
  EXPECT_THROW(LoopRunner{o}, Error);
}

}  // namespace
}  // namespace atc::pipeline
