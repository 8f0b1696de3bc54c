#include "atc/pipeline/telemetry.h"

#include <cerrno>
#include <chrono>
#include <cstring>
#include <initializer_list>
#include <memory>
#include <string>

#include <sys/stat.h>

#include "atc/common/csv.h"
#include "atc/common/error.h"
#include "atc/common/file_io.h"

#include <fcntl.h>
#include <unistd.h>

namespace atc::pipeline {
namespace {

constexpr char kMagic[8] = {'A', 'T', 'C', 'T', 'L', 'M', '0', '1'};
constexpr std::uint32_t kVersion = 3;

bool WriteAll(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

}  // namespace

std::string SpindleStateText(std::uint8_t spindle_on) {
  return spindle_on == kSpindleStateNotRecorded ? std::string() : std::to_string(spindle_on);
}

const char* TelemetryFieldListV1() {
  return "t_s,home_x_mm,home_y_mm,home_z_mm,target_x_mm,target_y_mm,target_z_mm,actual_x_mm,"
         "actual_y_mm,actual_z_mm,q_cmd_0,q_cmd_1,q_cmd_2,q_meas_0,q_meas_1,q_meas_2,spindle_rpm,"
         "margin_mm,following_error_mm,tracker_age_s,exec_us,faults,mode,bc_status,safe_cause,"
         "phases,contacts,powered";
}

// Versions 2 and 3 append the fields that took pad bytes of version 1.
const char* TelemetryFieldListV2() {
  static const std::string fields = std::string(TelemetryFieldListV1()) + ",spindle_on";
  return fields.c_str();
}

const char* TelemetryFieldList() {
  static const std::string fields = std::string(TelemetryFieldListV2()) + ",sam_state";
  return fields.c_str();
}

TelemetryWriter::TelemetryWriter(const std::filesystem::path& path)
    : path_(path),
      partial_(path.string() + ".partial"),
      ring_(std::make_unique<SpscRing<TelemetryRecord, kRingCapacity>>()) {
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  OpenPartial();
  const std::string fields = TelemetryFieldList();
  const std::uint32_t header[3] = {kVersion, static_cast<std::uint32_t>(sizeof(TelemetryRecord)),
                                   static_cast<std::uint32_t>(fields.size())};
  const bool ok = WriteAll(fd_, kMagic, sizeof(kMagic)) && WriteAll(fd_, header, sizeof(header)) &&
                  WriteAll(fd_, fields.data(), fields.size());
  if (!ok) {
    ::close(fd_);
    fd_ = -1;
    ATC_THROW_UNLESS(false, partial_.string() << ": cannot write header");
  }
  thread_ = std::thread([this] { Drain(); });
}

// The loop may run with real-time privileges, so the file is never opened
// through a symbolic link (which could point the records at any file the
// process may write), is created new, and is not world-readable or writable.
void TelemetryWriter::OpenPartial() {
  struct stat st {};
  ATC_THROW_UNLESS(::lstat(path_.c_str(), &st) != 0 || !S_ISLNK(st.st_mode),
                   path_.string() << ": is a symbolic link; refusing to write telemetry through "
                                     "it (name a regular file)");
  if (::lstat(partial_.c_str(), &st) == 0) {
    ATC_THROW_UNLESS(!S_ISLNK(st.st_mode),
                     partial_.string() << ": is a symbolic link; refusing to write telemetry "
                                          "through it (remove it)");
    ATC_THROW_UNLESS(S_ISREG(st.st_mode), partial_.string()
                                              << ": exists and is not a regular file (remove it)");
    // The leftover of an interrupted run; unlink() removes the name only.
    ATC_THROW_UNLESS(::unlink(partial_.c_str()) == 0,
                     partial_.string() << ": cannot remove the leftover of an interrupted run: "
                                       << std::strerror(errno));
  }
  fd_ = ::open(partial_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0640);
  if (fd_ < 0) {
    const int e = errno;
    ATC_THROW_UNLESS(e != ELOOP, partial_.string() << ": is a symbolic link; refusing to write "
                                                      "telemetry through it (remove it)");
    ATC_THROW_UNLESS(e != EEXIST, partial_.string()
                                      << ": was created by someone else while opening it");
    ATC_THROW_UNLESS(false, partial_.string() << ": cannot create: " << std::strerror(e));
  }
}

TelemetryWriter::~TelemetryWriter() {
  try {
    Stop();
  } catch (...) {
    // Destructors must not throw; the .partial file stays for inspection.
  }
}

void TelemetryWriter::Drain() {
  constexpr std::size_t kBatch = 256;
  TelemetryRecord batch[kBatch];
  for (;;) {
    std::size_t n = 0;
    while (n < kBatch && ring_->TryPop(&batch[n])) ++n;
    if (n > 0) {
      if (!WriteAll(fd_, batch, n * sizeof(TelemetryRecord))) io_error_ = true;
      written_ += n;
      continue;
    }
    if (stop_.load(std::memory_order_acquire)) {
      // One more pass after the stop flag so nothing pushed before Stop() is lost.
      while (ring_->TryPop(&batch[0])) {
        if (!WriteAll(fd_, batch, sizeof(TelemetryRecord))) io_error_ = true;
        ++written_;
      }
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

void TelemetryWriter::Stop() {
  if (stopped_) return;
  stopped_ = true;
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  const bool synced = ::fsync(fd_) == 0;
  ::close(fd_);
  fd_ = -1;
  ATC_THROW_UNLESS(!io_error_ && synced, partial_.string() << ": write failed");
  ATC_THROW_UNLESS(::rename(partial_.c_str(), path_.c_str()) == 0,
                   path_.string() << ": rename failed: " << std::strerror(errno));
}

std::vector<TelemetryRecord> ReadTelemetry(const std::filesystem::path& path) {
  const std::string data = ReadFileToString(path);
  const std::string name = path.string();
  ATC_THROW_UNLESS(data.size() >= 20 && std::memcmp(data.data(), kMagic, 8) == 0,
                   name << ": not an ATC telemetry file (bad magic)");
  std::uint32_t header[3];
  std::memcpy(header, data.data() + 8, sizeof(header));
  ATC_THROW_UNLESS(header[0] >= 1 && header[0] <= kVersion,
                   name << ": unsupported telemetry version " << header[0] << " (expected 1 to "
                        << kVersion << ")");
  const bool v1 = header[0] == 1;
  const char* fields = v1 ? TelemetryFieldListV1()
                          : (header[0] == 2 ? TelemetryFieldListV2() : TelemetryFieldList());
  ATC_THROW_UNLESS(header[1] == sizeof(TelemetryRecord),
                   name << ": record size " << header[1] << " != " << sizeof(TelemetryRecord));
  const std::size_t fields_end = 20 + static_cast<std::size_t>(header[2]);
  ATC_THROW_UNLESS(fields_end <= data.size(), name << ": truncated header");
  ATC_THROW_UNLESS(header[2] == std::strlen(fields) && data.compare(20, header[2], fields) == 0,
                   name << ": field list does not match version " << header[0] << " of the format");
  const std::size_t n = (data.size() - fields_end) / sizeof(TelemetryRecord);
  std::vector<TelemetryRecord> records(n);
  if (n > 0) std::memcpy(records.data(), data.data() + fields_end, n * sizeof(TelemetryRecord));
  // Version 1 did not record the actual state: its pad byte 0 is no evidence of
  // "off". Versions 1 and 2 had no SAM: their pad byte 0 is sam_state inactive.
  if (v1) {
    for (TelemetryRecord& r : records) r.spindle_on = kSpindleStateNotRecorded;
  }
  return records;
}

void AppendTelemetryRow(const TelemetryRecord& r, std::string* out) {
  const auto num = [out](double v) {
    *out += FormatDouble(v, 12);
    *out += ',';
  };
  num(r.t_s);
  for (const double* v : {r.home_K, r.target_K, r.actual_K, r.q_cmd, r.q_meas}) {
    for (int k = 0; k < 3; ++k) num(v[k]);
  }
  num(r.spindle_rpm);
  num(r.margin_mm);
  num(r.following_error_mm);
  num(r.tracker_age_s);
  num(r.exec_us);
  *out += std::to_string(r.faults) + ',' + std::to_string(r.mode) + ',' +
          std::to_string(r.bc_status) + ',' + std::to_string(r.safe_cause) + ',' +
          std::to_string(r.phases) + ',' + std::to_string(r.contacts) + ',' +
          std::to_string(r.powered) + ',' + SpindleStateText(r.spindle_on) + ',' +
          std::to_string(r.sam_state);
}

void WriteTelemetryCsv(const std::vector<TelemetryRecord>& records,
                       const std::filesystem::path& path) {
  std::string out = TelemetryFieldList();
  out += '\n';
  for (const auto& r : records) {
    AppendTelemetryRow(r, &out);
    out += '\n';
  }
  WriteFileAtomically(path, out);
}

}  // namespace atc::pipeline
