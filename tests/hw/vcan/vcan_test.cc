// The real-kernel test (CTest label `vcan`). This machine's kernel has no
// AF_CAN, so the test boots Debian's kernel in QEMU (TCG) with an initramfs it
// builds here: busybox (static), can.ko, can-raw.ko, can-dev.ko and vcan.ko
// (inserted in that order) and the statically linked atc_vcan_guest, which
// runs the CANopen master against simulated drives over vcan0 through the
// real SocketCAN transport and prints one line per scenario and a result line.
// The initramfs also holds the dynamically linked `atc` (with the shared
// libraries ldd resolves here and the program interpreter, at their paths)
// and the files of an `atc run` on vcan0, which case atc_run_killed kills.
//
// Skipped (GTEST_SKIP) only where QEMU cannot run at all: no
// qemu-system-x86_64, or QEMU exits before the guest kernel prints anything.
// Missing kernel, modules or busybox are failures: scripts/packages/hw.txt
// installs them.
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/utsname.h>

#include "atc/common/file_io.h"

#include <dirent.h>
#include <elf.h>
#include <unistd.h>

#ifndef ATC_VCAN_GUEST
#error "ATC_VCAN_GUEST must name the guest binary"
#endif
#ifndef ATC_VCAN_ATC
#error "ATC_VCAN_ATC must name the atc binary"
#endif

namespace {

bool IsFile(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string FindInPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const std::string candidate = dir + "/" + name;
    if (IsFile(candidate) && ::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return "";
}

/// True when `path` is an ELF executable without a program interpreter.
bool IsStaticElf(const std::string& path) {
  const std::string bytes = ReadFile(path);
  if (bytes.size() < sizeof(Elf64_Ehdr) || bytes.compare(0, 4,
                                                         "\x7f"
                                                         "ELF") != 0)
    return false;
  Elf64_Ehdr eh;
  std::memcpy(&eh, bytes.data(), sizeof(eh));
  if (eh.e_ident[EI_CLASS] != ELFCLASS64) return false;
  for (int i = 0; i < eh.e_phnum; ++i) {
    const std::size_t off = eh.e_phoff + static_cast<std::size_t>(i) * eh.e_phentsize;
    if (off + sizeof(Elf64_Phdr) > bytes.size()) return false;
    Elf64_Phdr ph;
    std::memcpy(&ph, bytes.data() + off, sizeof(ph));
    if (ph.p_type == PT_INTERP) return false;
  }
  return true;
}

/// The newest /boot/vmlinuz-<v> that has /lib/modules/<v>/kernel/net/can/can.ko.
std::string FindKernel(std::string* version) {
  std::vector<std::string> versions;
  if (DIR* d = ::opendir("/boot")) {
    while (dirent* e = ::readdir(d)) {
      const std::string name = e->d_name;
      if (name.rfind("vmlinuz-", 0) == 0) versions.push_back(name.substr(8));
    }
    ::closedir(d);
  }
  std::sort(versions.rbegin(), versions.rend());
  for (const std::string& v : versions) {
    if (IsFile("/lib/modules/" + v + "/kernel/net/can/can.ko")) {
      *version = v;
      return "/boot/vmlinuz-" + v;
    }
  }
  return "";
}

/// A "newc" cpio archive (the initramfs format), written by hand so the test
/// needs no cpio tool. The kernel does not create missing parents: File adds
/// the directories of its path first.
class Cpio {
 public:
  void Dir(const std::string& name) {
    if (dirs_.insert(name).second) Entry(name, 040755, "");
  }
  void File(const std::string& name, const std::string& data, bool executable) {
    for (std::size_t slash = name.find('/'); slash != std::string::npos;
         slash = name.find('/', slash + 1)) {
      Dir(name.substr(0, slash));
    }
    Entry(name, executable ? 0100755 : 0100644, data);
  }
  std::string Finish() {
    Entry("TRAILER!!!", 0, "");
    return out_;
  }

 private:
  void Entry(const std::string& name, unsigned mode, const std::string& data) {
    char header[111];
    std::snprintf(header, sizeof(header),
                  "070701%08X%08X%08X%08X%08X%08X%08X%08X%08X%08X%08X%08X%08X", ino_++, mode, 0u,
                  0u, 1u, 0u, static_cast<unsigned>(data.size()), 0u, 0u, 0u, 0u,
                  static_cast<unsigned>(name.size() + 1), 0u);
    out_.append(header, 110);
    out_ += name;
    out_.push_back('\0');
    Pad();
    out_ += data;
    Pad();
  }
  void Pad() {
    while (out_.size() % 4 != 0) out_.push_back('\0');
  }
  std::string out_;
  std::set<std::string> dirs_;
  unsigned ino_{1};
};

/// The shared libraries `exe` loads, as ldd resolves them on this host
/// (absolute paths, the program interpreter among them); the guest's loader,
/// without an ld.so.cache, finds them at the same paths of its default
/// search. *error says what ldd could not resolve.
std::vector<std::string> SharedLibraries(const std::string& exe, std::string* error) {
  std::vector<std::string> libs;
  FILE* ldd = ::popen(("ldd '" + exe + "' 2>&1").c_str(), "r");
  if (ldd == nullptr) {
    *error = "cannot run ldd";
    return libs;
  }
  char line[2048];
  while (std::fgets(line, sizeof(line), ldd) != nullptr) {
    std::istringstream fields(line);
    std::string name, arrow, path;
    fields >> name >> arrow >> path;
    if (arrow == "=>" && !path.empty() && path[0] == '/') {
      libs.push_back(path);
    } else if (arrow == "=>") {
      *error += std::string(line);  // "libx.so => not found"
    } else if (!name.empty() && name[0] == '/') {
      libs.push_back(name);  // The program interpreter, e.g. /lib64/ld-linux-x86-64.so.2.
    }
  }
  if (::pclose(ldd) != 0) *error += "ldd failed on " + exe;
  return libs;
}

/// The files of the `atc run` that case atc_run_killed starts in the guest
/// (guest directory /atc_run), file name -> contents. The drives are the
/// guest's SimulatedDs402Nodes on vcan0 (node ids 1-3, default axes); the
/// guest plays their negative limit switches at -1 mm, which the calibration
/// records as the homing offsets (a run on a real stage is refused without
/// them). The scripted hand holds the burr at the home position, far from the
/// one constraint triangle, so the pipeline powers the spindle.
/// The stage values suit a lab bus too (hw/README.md): TCG runs the
/// pipeline, the three drive threads and the CAN traffic on two emulated
/// CPUs, which misses deadlines and TPDOs at a 1 ms SYNC, so the SYNC and
/// loop period is 4 ms and a feedback lag of 3 SYNCs is allowed. The master
/// heartbeat is 10 ms and the consumer time 80 ms: the last heartbeat before
/// the kill plus the consumer time stays inside the 100 ms bound the case
/// asserts, and 70 ms of it absorbs the VM's stalls.
std::map<std::string, std::string> AtcRunFiles() {
  return {
      {"run.json", R"json({
  "comment": "atc run of the vcan test's case atc_run_killed (written by vcan_test.cc)",
  "constraints": ["constraint.obj"],
  "mode": "EM",
  "calibration": "cal.json",
  "motors": "socketcan:vcan0",
  "stage_config": "stage.json",
  "tracker": "sim",
  "hand": "hand.csv",
  "camera": {"rate_hz": 60, "latency_s": 0.01, "noise_mm": 0.0},
  "period_s": 0.004,
  "telemetry": "/tmp/atc_run.atctlm"
}
)json"},
      {"stage.json", R"json({
  "can_interface": "vcan0",
  "node_ids": [1, 2, 3],
  "sync_period_ms": 4.0,
  "sdo_timeout_ms": 100,
  "heartbeat_period_ms": 100,
  "heartbeat_timeout_ms": 350,
  "master_node_id": 127,
  "master_heartbeat_period_ms": 10,
  "drive_heartbeat_timeout_ms": 80,
  "abort_connection_option": 3,
  "quick_stop_option": 2,
  "sync_counter": {"max_feedback_lag_syncs": 3},
  "spindle": {"node": 1, "output": "digital_output_0x60FE", "bit": 16, "refresh_cycles": 10,
              "readback": "digital_output_0x60FE", "mismatch_timeout_ms": 100}
}
)json"},
      {"cal.json", R"json({
  "format": "atc-calibration",
  "version": 1,
  "created": "2026-12-21T00:00:00Z",
  "X_CA": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "translation_mm": [0, 0, 0]},
  "registration_rms_mm": 0.05,
  "r_A_mm": [0, 0, 150],
  "pivot_rms_mm": 0.05,
  "burr_radius_mm": 2.5,
  "homing_offsets_mm": [-1.0, -1.0, -1.0]
}
)json"},
      {"constraint.obj", "v 100 100 100\nv 110 100 100\nv 100 110 100\nf 1 2 3\n"},
      {"hand.csv", "t_s,x_mm,y_mm,z_mm\n0,0,0,0\n1,0,0,0\n"},
  };
}

/// Adds `atc`, its shared libraries and the run files (also written to `work`,
/// kept with a failed run's console log).
void AddAtcRun(Cpio* cpio, const std::string& work) {
  const std::string atc = ATC_VCAN_ATC;
  ASSERT_TRUE(IsFile(atc)) << atc << " missing";
  std::string error;
  const std::vector<std::string> libs = SharedLibraries(atc, &error);
  ASSERT_TRUE(error.empty() && !libs.empty()) << "ldd " << atc << ": " << error;
  cpio->File("bin/atc", ReadFile(atc), true);
  for (const std::string& lib : libs) cpio->File(lib.substr(1), ReadFile(lib), true);
  for (const auto& [name, text] : AtcRunFiles()) {
    atc::WriteFileAtomically(work + "/atc_run/" + name, text);
    cpio->File("atc_run/" + name, text, false);
  }
}

const char* const kInit = R"(#!/bin/busybox sh
/bin/busybox mount -t proc proc /proc
/bin/busybox mount -t sysfs sys /sys
/bin/busybox mount -t devtmpfs dev /dev
echo ATC_VCAN_KERNEL_UP
for m in can can-raw can-dev vcan; do
  /bin/busybox insmod /lib/can/$m.ko || echo "ATC_VCAN_SETUP_FAILED insmod $m"
done
/bin/busybox ip link add dev vcan0 type vcan || echo "ATC_VCAN_SETUP_FAILED ip link add vcan0"
/bin/busybox ip link set up vcan0 || echo "ATC_VCAN_SETUP_FAILED ip link set up vcan0"
echo ATC_VCAN_BOOTED
/bin/atc_vcan_guest
echo "ATC_VCAN_GUEST_EXIT $?"
/bin/busybox poweroff -f
)";

/// The scenario lines of the console, name -> line; every verdict must be
/// PASS but for the SKIP of the kill cases (RecordProperty keeps it). Sets
/// *result to the result line.
std::map<std::string, std::string> ParseCases(const std::string& console, std::string* result) {
  std::map<std::string, std::string> cases;
  std::istringstream lines(console);
  std::string line;
  while (std::getline(lines, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream fields(line);
    std::string tag, name, verdict;
    fields >> tag;
    if (tag == "ATC_VCAN_CASE") {
      fields >> name >> verdict;
      cases[name] = line;
      // The kill cases need a VM fast enough to keep the master's heartbeat
      // within the drives' consumer time; on a host too loaded for that they
      // say SKIP and why.
      if ((name == "master_killed" || name == "atc_run_killed") && verdict == "SKIP") {
        ::testing::Test::RecordProperty(name, line);
      } else {
        EXPECT_EQ(verdict, "PASS") << line;
      }
      std::printf("  %s\n", line.c_str());
    } else if (tag == "ATC_VCAN_RESULT") {
      *result = line;
    } else if (tag == "ATC_VCAN_ATC_LOG") {
      std::printf("  %s\n", line.c_str());  // atc's output of a failed atc_run_killed.
    }
  }
  return cases;
}

TEST(VcanVm, CanopenMasterAgainstSimulatedDrivesOverRealSocketCan) {
  const std::string qemu = FindInPath("qemu-system-x86_64");
  if (qemu.empty()) {
    GTEST_SKIP() << "qemu-system-x86_64 not found: QEMU cannot run here (Debian package "
                    "qemu-system-x86, listed in scripts/packages/hw.txt)";
  }
  std::string version;
  const std::string kernel = FindKernel(&version);
  ASSERT_FALSE(kernel.empty())
      << "no /boot/vmlinuz-* with CAN modules: install linux-image-amd64 (scripts/packages/hw.txt)";
  const std::string busybox = "/bin/busybox";
  ASSERT_TRUE(IsFile(busybox) && IsStaticElf(busybox))
      << busybox << " missing or not static: install busybox-static";
  const std::string guest = ATC_VCAN_GUEST;
  ASSERT_TRUE(IsStaticElf(guest)) << guest << " must be a statically linked executable";

  // The initramfs.
  const std::string work = ::testing::TempDir() + "atc_vcan_" + std::to_string(::getpid());
  ::mkdir(work.c_str(), 0755);
  const std::string modules = "/lib/modules/" + version + "/kernel/";
  const std::vector<std::pair<std::string, std::string>> kos = {
      {"can", "net/can/can.ko"},
      {"can-raw", "net/can/can-raw.ko"},
      {"can-dev", "drivers/net/can/dev/can-dev.ko"},
      {"vcan", "drivers/net/can/vcan.ko"}};
  Cpio cpio;
  for (const char* d : {"bin", "dev", "proc", "sys", "tmp", "lib", "lib/can"}) cpio.Dir(d);
  cpio.File("init", kInit, true);
  cpio.File("bin/busybox", ReadFile(busybox), true);
  cpio.File("bin/atc_vcan_guest", ReadFile(guest), true);
  for (const auto& [name, path] : kos) {
    ASSERT_TRUE(IsFile(modules + path)) << "missing kernel module " << modules + path;
    cpio.File("lib/can/" + name + ".ko", ReadFile(modules + path), false);
  }
  ASSERT_NO_FATAL_FAILURE(AddAtcRun(&cpio, work));
  const std::string initrd = work + "/initrd.cpio";
  {
    std::ofstream out(initrd, std::ios::binary);
    out << cpio.Finish();
    ASSERT_TRUE(out.good()) << "cannot write " << initrd;
  }

  // Boot it. `timeout` bounds the run even if the guest hangs; -no-reboot
  // with panic=-1 turns a kernel panic into an exit. The initramfs (about
  // 100 MB with atc's libraries) is in memory twice while the kernel unpacks
  // it, and atc locks its pages (mlockall): 1 GB.
  const std::string log = work + "/console.log";
  const std::string cmd = "timeout -k 5 180 " + qemu +
                          " -machine q35 -accel tcg -cpu max -smp 2 -m 1024 -nodefaults"
                          " -display none -serial stdio -no-reboot -kernel " +
                          kernel + " -initrd " + initrd +
                          " -append 'console=ttyS0 panic=-1 quiet loglevel=3' < /dev/null > " +
                          log + " 2>&1";
  const auto t0 = std::chrono::steady_clock::now();
  const int status = std::system(cmd.c_str());
  const double vm_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string console = ReadFile(log);
  std::printf("VM run: %.1f s (QEMU exit status %d), console log %s\n", vm_s, status, log.c_str());
  RecordProperty("vm_seconds", std::to_string(vm_s));

  if (console.find("ATC_VCAN_KERNEL_UP") == std::string::npos &&
      console.find("Linux version") == std::string::npos && vm_s < 30.0) {
    GTEST_SKIP() << "QEMU cannot run here (it exited after " << vm_s
                 << " s without booting the kernel):\n"
                 << console.substr(0, 2000);
  }
  ASSERT_NE(console.find("ATC_VCAN_BOOTED"), std::string::npos) << console;
  EXPECT_EQ(console.find("ATC_VCAN_SETUP_FAILED"), std::string::npos) << console;

  std::string result;
  const std::map<std::string, std::string> cases = ParseCases(console, &result);
  for (const char* required :
       {"socketcan_open", "timestamps", "configure", "enable_first_setpoint_is_actual",
        "trajectory", "heartbeat_loss", "emcy", "bus_off", "tmlcan_refused", "shutdown",
        "master_killed", "atc_run_killed"}) {
    EXPECT_EQ(cases.count(required), 1u) << "scenario " << required << " did not run\n" << console;
  }
  ASSERT_FALSE(result.empty()) << "no result line\n" << console;
  EXPECT_NE(result.find(" failed=0 "), std::string::npos) << result;
  EXPECT_NE(console.find("ATC_VCAN_GUEST_EXIT 0"), std::string::npos) << console;
  std::printf("  %s\n", result.c_str());
  // Keep the console log, the initramfs and the run files of a failed run.
  if (!HasFailure()) std::filesystem::remove_all(work);
}

}  // namespace
