#pragma once
/// @file
/// The parameter provider of Fig. 2: every tick's state goes into a lock-free
/// single-producer/single-consumer ring; a non-real-time thread drains it to a
/// telemetry file.
///
/// File format "ATCTLM" version 3 (little-endian):
///   magic "ATCTLM01" (8 bytes), u32 version = 3, u32 record_size,
///   u32 field_list_length, field_list (comma-separated names, ASCII),
///   then records of record_size bytes (TelemetryRecord, packed as declared).
/// Version 1 had the same record size without `spindle_on` (a pad byte, 0);
/// ReadTelemetry still reads it, with spindle_on = kSpindleStateNotRecorded.
/// Version 2 had the last pad byte (0) where version 3 has `sam_state`: read
/// as 0, inactive, which it was (no SAM before version 3).
/// The writer streams to "<path>.partial" and renames it to <path> when
/// stopped, so a complete file is never half written; after a crash the
/// .partial file is still readable (a trailing partial record is ignored).

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

namespace atc::pipeline {

/// One tick. Plain data, fixed size; positions in mm in the constraint frame K
/// unless named otherwise; joints in joint units (mm for the stage).
struct TelemetryRecord {
  double t_s{0};
  double home_K[3]{};     ///< Home position (after SM oscillation).
  double target_K[3]{};   ///< BC target.
  double actual_K[3]{};   ///< Burr centre from joint feedback (FK), in K.
  double q_cmd[3]{};      ///< Commanded joints.
  double q_meas[3]{};     ///< Measured joints.
  double spindle_rpm{0};  ///< Commanded speed (0 = power off).
  double margin_mm{0};    ///< Reachability margin of the target.
  double following_error_mm{0};
  double tracker_age_s{0};     ///< Age of the older of the two poses used.
  double exec_us{0};           ///< Tick execution time.
  std::uint32_t faults{0};     ///< MotorFault bits.
  std::uint8_t mode{0};        ///< control::Mode.
  std::uint8_t bc_status{0};   ///< control::ControlStatus.
  std::uint8_t safe_cause{0};  ///< SafeCause (0 = none: operating).
  std::uint8_t phases{0};
  std::uint8_t contacts{0};
  std::uint8_t powered{0};  ///< 1 when the spindle is allowed to run (the command).
  /// The spindle enable as the motor bus reported it at this tick's Read
  /// (JointState::spindle_on: the state after the previous ticks' commands),
  /// 1 = on, 0 = off, kSpindleStateNotRecorded in files of version 1.
  std::uint8_t spindle_on{0};
  std::uint8_t sam_state{0};  ///< SamState (semi_automatic.h); 0 outside SAM.
};
inline constexpr std::uint8_t kSpindleStateNotRecorded = 255;
static_assert(sizeof(TelemetryRecord) == 21 * 8 + 16, "TelemetryRecord layout changed");

/// Comma-separated field names matching TelemetryRecord (vectors expanded).
const char* TelemetryFieldList();
/// The field list of version 1 files (without spindle_on).
const char* TelemetryFieldListV1();
/// The field list of version 2 files (without sam_state).
const char* TelemetryFieldListV2();

/// Appends the CSV cells of one record in the order of TelemetryFieldList(),
/// comma-separated, with no leading or trailing comma and no newline. Every
/// CSV writer of these columns uses it, so a file's columns always match the
/// header: doubles with 12 significant digits, integers in decimal, and
/// spindle_on as SpindleStateText() (empty when not recorded).
void AppendTelemetryRow(const TelemetryRecord& record, std::string* out);

/// Lock-free ring, one producer thread and one consumer thread.
template <typename T, std::size_t kCapacity>
class SpscRing {
  static_assert((kCapacity & (kCapacity - 1)) == 0, "capacity must be a power of two");

 public:
  /// Producer side; false (and a drop counted) when full. Wait-free.
  bool TryPush(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    const std::size_t tail = tail_.load(std::memory_order_acquire);
    if (head - tail == kCapacity) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    slots_[head & (kCapacity - 1)] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  /// Consumer side; false when empty.
  bool TryPop(T* value) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    const std::size_t head = head_.load(std::memory_order_acquire);
    if (tail == head) return false;
    *value = slots_[tail & (kCapacity - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }
  std::size_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  std::array<T, kCapacity> slots_{};
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
  std::atomic<std::size_t> dropped_{0};
};

/// Drains a ring of TelemetryRecord to a file on its own thread.
class TelemetryWriter {
 public:
  static constexpr std::size_t kRingCapacity = 1 << 14;  ///< 16 s at 1 kHz.
  /// Streams into <path>.partial, created new with mode 0640 and never through
  /// a symbolic link (a leftover regular .partial of an interrupted run is
  /// replaced).
  /// @throws atc::Error naming the path when the file cannot be created, or
  ///         when <path> or <path>.partial is a symbolic link.
  explicit TelemetryWriter(const std::filesystem::path& path);
  /// Stops (flushes and renames) if still running.
  ~TelemetryWriter();
  TelemetryWriter(const TelemetryWriter&) = delete;
  TelemetryWriter& operator=(const TelemetryWriter&) = delete;

  /// Real-time side: noexcept, allocation-free. False when the ring is full.
  bool Push(const TelemetryRecord& record) noexcept { return ring_->TryPush(record); }
  /// Drains what is left, fsyncs and renames <path>.partial to <path>.
  /// @throws atc::Error on an IO failure.
  void Stop();
  std::size_t written() const { return written_.load(); }
  std::size_t dropped() const { return ring_->dropped(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  void OpenPartial();
  void Drain();
  std::filesystem::path path_;
  std::filesystem::path partial_;
  int fd_{-1};
  /// On the heap, allocated once by the constructor before the loop runs: the
  /// ring is kRingCapacity records (megabytes), more than the stack of a
  /// thread that constructs its writer (a real-time thread may have a small
  /// stack). Never null while the writer exists.
  std::unique_ptr<SpscRing<TelemetryRecord, kRingCapacity>> ring_;
  std::atomic<bool> stop_{false};
  std::atomic<std::size_t> written_{0};
  std::atomic<bool> io_error_{false};
  std::thread thread_;
  bool stopped_{false};
};

/// Reads a telemetry file (complete or .partial), of version 2 or 1.
/// @throws atc::Error naming the file on a bad magic, version, record size or
///         field list.
std::vector<TelemetryRecord> ReadTelemetry(const std::filesystem::path& path);

/// The CSV text of a spindle_on value: "0", "1", or "" when not recorded.
std::string SpindleStateText(std::uint8_t spindle_on);

/// Writes records as CSV (header = TelemetryFieldList()), atomically.
void WriteTelemetryCsv(const std::vector<TelemetryRecord>& records,
                       const std::filesystem::path& path);

}  // namespace atc::pipeline
