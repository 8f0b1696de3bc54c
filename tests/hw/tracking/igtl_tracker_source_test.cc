#include "atc/hw/tracking/igtl_tracker_source.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <sys/socket.h>

#include "atc/common/error.h"
#include "atc/hw/tracking/igtl_codec.h"
#include "atc/hw/tracking/tracking_common.h"

#include "utils/alloc_counter.h"
#include "utils/test_meshes.h"
#include <arpa/inet.h>
#include <netinet/in.h>
#include <openigtlink/igtlClientSocket.h>
#include <openigtlink/igtlMessageHeader.h>
#include <openigtlink/igtlStatusMessage.h>
#include <openigtlink/igtlTrackingDataMessage.h>
#include <openigtlink/igtlTransformMessage.h>
#include <poll.h>
#include <unistd.h>

// End-to-end tests: a test server on 127.0.0.1 (ephemeral port) streams
// TRANSFORM and TDATA messages packed by libOpenIGTLink 1.11, the reference
// implementation, to the client. Waiting is event-driven (poll the client's
// counters until a deadline); no test asserts on durations.

namespace atc::hw {
namespace {

using pipeline::HwStatus;
using pipeline::TrackedBody;
using pipeline::TrackedPose;
namespace oigtl = openigtlink;

constexpr double kWaitS = 10.0;  // generous: asan builds on a loaded 2-core VM

// An accepted connection, used through libOpenIGTLink's Send/Receive. Closes
// its descriptor: libOpenIGTLink 1.11's CloseSocket() only shuts it down, which
// leaks one descriptor per connection (and, past FD_SETSIZE, aborts the
// library's select() in long --gtest_repeat runs).
class AcceptedSocket : public igtl::ClientSocket {
 public:
  using Pointer = igtl::SmartPointer<AcceptedSocket>;
  static Pointer Adopt(int fd) {
    Pointer p = new AcceptedSocket;
    p->UnRegister();
    p->m_SocketDescriptor = fd;
    return p;
  }
  void Close() {
    const int fd = m_SocketDescriptor;
    CloseSocket();  // shutdown(), sets the descriptor to -1
    if (fd >= 0) ::close(fd);
  }

 protected:
  AcceptedSocket() = default;
  ~AcceptedSocket() override { Close(); }
};

// True when the peer of the accepted socket `fd` is a socket of this process,
// found by its local address among this process's descriptors: the client
// under test, not one of another process.
bool PeerIsInThisProcess(int fd) {
  sockaddr_in peer{};
  socklen_t size = sizeof(peer);
  if (::getpeername(fd, reinterpret_cast<sockaddr*>(&peer), &size) != 0) return false;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc/self/fd", ec)) {
    const std::string name = entry.path().filename().string();
    const int other = std::atoi(name.c_str());
    if (other == fd || name != std::to_string(other)) continue;
    sockaddr_in local{};
    socklen_t local_size = sizeof(local);
    if (::getsockname(other, reinterpret_cast<sockaddr*>(&local), &local_size) == 0 &&
        local_size == sizeof(local) && local.sin_family == AF_INET &&
        local.sin_port == peer.sin_port && local.sin_addr.s_addr == peer.sin_addr.s_addr) {
      return true;
    }
  }
  return false;
}

// A PLUS-like test server on 127.0.0.1: one listening socket, at most one
// client.
//
// Tests run in parallel processes (ctest -j, other worktrees on the same
// host), all taking ephemeral loopback ports. Two rules keep them apart:
//  - a port a client is pointed at stays bound by the test for as long as the
//    client may connect to it (kReserved: bound, not yet listening, so
//    connects are refused and no other process can bind the port);
//  - Accept() takes only connections from this process: a client of another
//    process that was pointed at a port before it was ours is turned away.
class TestServer {
 public:
  enum class Mode : std::uint8_t {
    kListening,  ///< Listens at once.
    kReserved,   ///< Bound only: connects are refused until Listen().
  };
  /// Binds 127.0.0.1 at an ephemeral port; port() is -1 on error.
  explicit TestServer(Mode mode = Mode::kListening) {
    Bind();
    if (mode == Mode::kListening) Listen();
  }
  ~TestServer() {
    CloseClient();
    if (fd_ >= 0) ::close(fd_);
  }
  TestServer(const TestServer&) = delete;
  TestServer& operator=(const TestServer&) = delete;
  int port() const { return port_; }

  /// Starts listening (a no-op when listening). Returns false on error.
  bool Listen() {
    if (port_ < 0) return false;
    if (!listening_) listening_ = ::listen(fd_, 4) == 0;
    return listening_;
  }

  /// Accepts the next connection from this process, waiting up to kWaitS.
  bool Accept() {
    CloseClient();
    if (!listening_) return false;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(kWaitS);
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      pollfd p{fd_, POLLIN, 0};
      if (left.count() <= 0 || ::poll(&p, 1, static_cast<int>(left.count())) != 1) return false;
      const int fd = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd < 0) continue;
      if (PeerIsInThisProcess(fd)) {
        client_ = AcceptedSocket::Adopt(fd);
        return true;
      }
      ::close(fd);  // another process's client
    }
  }
  void CloseClient() {
    if (client_.IsNotNull()) client_->Close();
    client_ = nullptr;
  }
  bool SendRaw(const std::vector<std::uint8_t>& bytes) {
    return client_.IsNotNull() && client_->Send(bytes.data(), static_cast<int>(bytes.size())) == 1;
  }
  bool Send(igtl::MessageBase* m) {
    m->Pack();
    return client_.IsNotNull() && client_->Send(m->GetPackPointer(), m->GetPackSize()) == 1;
  }
  igtl::ClientSocket* client() { return client_.GetPointer(); }

 private:
  // Binds 127.0.0.1:<ephemeral> (no SO_REUSEADDR: the port must not be shared).
  void Bind() {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) return;
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    socklen_t size = sizeof(a);
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
        ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &size) != 0) {
      return;
    }
    port_ = ntohs(a.sin_port);
  }

  int fd_{-1};
  int port_{-1};
  bool listening_{false};
  AcceptedSocket::Pointer client_;
};

igtl::Matrix4x4* ToIgtl(const Eigen::Matrix3d& R, const Eigen::Vector3d& p, igtl::Matrix4x4* m) {
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      (*m)[i][j] = i < 3 ? static_cast<float>(j < 3 ? R(i, j) : p(i)) : (j == 3 ? 1.0f : 0.0f);
    }
  }
  return m;
}

struct Pose {
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
};

Pose RandomPose(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> angle(-3.0, 3.0), pos(-400.0, 400.0);
  return {Eigen::AngleAxisd{angle(rng), testing::RandomUnitVector(rng)}.toRotationMatrix(),
          Eigen::Vector3d{pos(rng), pos(rng), pos(rng) + 1000.0}};
}

// (seconds, fraction) of the 32.32 stamp for t seconds since 1970.
std::pair<unsigned, unsigned> StampOf(double t) {
  const std::uint64_t ts = oigtl::SecondsToTimestamp(t);
  return {static_cast<unsigned>(ts >> 32), static_cast<unsigned>(ts & 0xFFFFFFFFu)};
}

igtl::TransformMessage::Pointer TransformMsg(const std::string& name, const Pose& pose,
                                             double sender_time_s = 0.0) {
  auto m = igtl::TransformMessage::New();
  m->SetDeviceName(name.c_str());
  igtl::Matrix4x4 mat;
  m->SetMatrix(*ToIgtl(pose.R, pose.p, &mat));
  const auto [sec, frac] = StampOf(sender_time_s);
  m->SetTimeStamp(sec, frac);
  return m;
}

igtl::TrackingDataMessage::Pointer TdataMsg(const std::vector<std::pair<std::string, Pose>>& tools,
                                            double sender_time_s = 0.0) {
  auto m = igtl::TrackingDataMessage::New();
  m->SetDeviceName("Tracker");
  for (const auto& [name, pose] : tools) {
    auto e = igtl::TrackingDataElement::New();
    e->SetName(name.c_str());
    e->SetType(igtl::TrackingDataElement::TYPE_6D);
    igtl::Matrix4x4 mat;
    e->SetMatrix(*ToIgtl(pose.R, pose.p, &mat));
    m->AddTrackingDataElement(e);
  }
  const auto [sec, frac] = StampOf(sender_time_s);
  m->SetTimeStamp(sec, frac);
  return m;
}

// Content of a TRANSFORM message (48 bytes) for hand-built messages.
std::vector<std::uint8_t> TransformContent(const Pose& pose) {
  auto m = TransformMsg("x", pose);
  m->Pack();
  const auto* b = static_cast<const std::uint8_t*>(m->GetPackBodyPointer());
  return std::vector<std::uint8_t>(b, b + m->GetPackBodySize());
}

// A whole packed message.
std::vector<std::uint8_t> Packed(igtl::MessageBase* m) {
  m->Pack();
  const auto* b = static_cast<const std::uint8_t*>(m->GetPackPointer());
  return std::vector<std::uint8_t>(b, b + m->GetPackSize());
}

IgtlTrackerOptions Options(int port) {
  IgtlTrackerOptions o;
  o.host = "127.0.0.1";
  o.port = port;
  o.bodies = {{"DeviceToTracker", TrackedBody::kDevice},
              {"ReferenceToTracker", TrackedBody::kBone},
              {"StylusTipToTracker", TrackedBody::kPointer}};
  o.reconnect_min_backoff_s = 0.01;
  o.reconnect_max_backoff_s = 0.1;
  o.idle_timeout_s = 0.0;
  return o;
}

bool WaitFor(const std::function<bool()>& condition, double timeout_s = kWaitS) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    if (condition()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return condition();
}

// Waits until `body` has a frame with sequence >= seq; returns it.
TrackedPose WaitForFrame(IgtlTrackerSource& source, TrackedBody body, std::uint64_t seq) {
  TrackedPose pose;
  const bool ok = WaitFor(
      [&] { return source.Latest(body, 1e300, &pose) == HwStatus::kOk && pose.sequence >= seq; });
  EXPECT_TRUE(ok) << "no frame " << seq << " of " << TrackedBodyName(body)
                  << "; last error: " << source.stats().last_error;
  return pose;
}

void ExpectPose(const TrackedPose& got, const Pose& want) {
  EXPECT_TRUE(got.visible);
  // float32 on the wire: ~1e-7 relative.
  EXPECT_TRUE(testing::CompareMatrices(got.X_WM.rotation(), want.R, 1e-6));
  EXPECT_TRUE(testing::CompareMatrices(got.X_WM.translation(), want.p, 2e-4));
  EXPECT_TRUE(got.X_WM.IsRigid(1e-12));
}

// A server and a started client connected to it.
struct Connected {
  explicit Connected(IgtlTrackerOptions o) : source((o.port = server.port(), std::move(o))) {
    source.Start();
    accepted = server.Accept();
  }
  TestServer server;
  IgtlTrackerSource source;
  bool accepted{false};
};

TEST(IgtlTrackerSource, TransformEndToEnd) {
  Connected c(Options(0));
  ASSERT_TRUE(c.accepted);
  std::mt19937_64 rng = testing::MakeRng(1);
  TrackedPose pose;
  EXPECT_EQ(c.source.Latest(TrackedBody::kDevice, 1e300, &pose), HwStatus::kNoData);
  for (std::uint64_t i = 1; i <= 20; ++i) {
    const Pose device = RandomPose(rng), bone = RandomPose(rng);
    const double sender = RealtimeSeconds();
    const double before = MonotonicSeconds();
    ASSERT_TRUE(c.server.Send(TransformMsg("DeviceToTracker", device, sender)));
    ASSERT_TRUE(c.server.Send(TransformMsg("ReferenceToTracker", bone, sender)));
    const TrackedPose d = WaitForFrame(c.source, TrackedBody::kDevice, i);
    const TrackedPose b = WaitForFrame(c.source, TrackedBody::kBone, i);
    const double after = MonotonicSeconds();
    EXPECT_EQ(d.sequence, i);
    ExpectPose(d, device);
    ExpectPose(b, bone);
    // Receive time on CLOCK_MONOTONIC, between sending and seeing the pose.
    EXPECT_GE(d.stamp_s, before);
    EXPECT_LE(d.stamp_s, after);
    IgtlPoseSample sample;
    ASSERT_EQ(c.source.LatestSample(TrackedBody::kDevice, 1e300, &sample), HwStatus::kOk);
    EXPECT_EQ(sample.pose.stamp_s, sample.receive_time_s);  // assumed_latency_s = 0
    EXPECT_NEAR(sample.sender_time_s, sender, 1e-6);        // 32.32 stamp kept
  }
  EXPECT_EQ(c.source.Latest(TrackedBody::kPointer, 1e300, &pose), HwStatus::kNoData);
  const IgtlTrackerStats s = c.source.stats();
  EXPECT_TRUE(s.connected);
  EXPECT_EQ(s.connects, 1u);
  EXPECT_EQ(s.transform_messages, 40u);
  EXPECT_EQ(s.poses_published, 40u);
  EXPECT_EQ(s.malformed_total(), 0u);
  EXPECT_EQ(s.latency_samples, 40u);
  EXPECT_GE(s.latency_min_s, 0.0);  // same host: one clock
  EXPECT_LE(s.latency_min_s, s.latency_mean_s);
  EXPECT_LE(s.latency_mean_s, s.latency_max_s);
}

TEST(IgtlTrackerSource, AssumedLatencyAndPreviousFrame) {
  IgtlTrackerOptions o = Options(0);
  o.assumed_latency_s = 0.03;
  Connected c(o);
  ASSERT_TRUE(c.accepted);
  std::mt19937_64 rng = testing::MakeRng(2);
  const Pose p1 = RandomPose(rng), p2 = RandomPose(rng);
  ASSERT_TRUE(c.server.Send(TransformMsg("DeviceToTracker", p1)));
  const TrackedPose f1 = WaitForFrame(c.source, TrackedBody::kDevice, 1);
  ASSERT_TRUE(c.server.Send(TransformMsg("DeviceToTracker", p2)));
  const TrackedPose f2 = WaitForFrame(c.source, TrackedBody::kDevice, 2);
  IgtlPoseSample sample;
  ASSERT_EQ(c.source.LatestSample(TrackedBody::kDevice, 1e300, &sample), HwStatus::kOk);
  // stamp_s = t_rx - assumed_latency_s, exactly (an absolute tolerance on the
  // difference would fail on hosts up for months, where one ulp of t_rx
  // exceeds it).
  EXPECT_EQ(sample.pose.stamp_s, sample.receive_time_s - 0.03);
  EXPECT_EQ(sample.sender_time_s, 0.0);  // sender put no stamp
  // A caller whose clock read precedes the newest stamp gets the one before.
  TrackedPose pose;
  ASSERT_EQ(c.source.Latest(TrackedBody::kDevice, f2.stamp_s, &pose), HwStatus::kOk);
  EXPECT_EQ(pose.sequence, 2u);
  ASSERT_EQ(c.source.Latest(TrackedBody::kDevice, std::nextafter(f2.stamp_s, 0.0), &pose),
            HwStatus::kOk);
  EXPECT_EQ(pose.sequence, 1u);
  ExpectPose(pose, p1);
  EXPECT_EQ(c.source.Latest(TrackedBody::kDevice, std::nextafter(f1.stamp_s, 0.0), &pose),
            HwStatus::kNoData);
  EXPECT_EQ(c.source.Latest(TrackedBody::kDevice, 1e300, nullptr), HwStatus::kError);
  EXPECT_EQ(c.source.Latest(static_cast<TrackedBody>(3), 1e300, &pose), HwStatus::kError);
}

TEST(IgtlTrackerSource, SenderTimeMappedToLoopClock) {
  IgtlTrackerOptions o = Options(0);
  o.stamp_source = IgtlStampSource::kSenderTime;
  // Wide enough that a stalled test thread (loaded machine) is no mismatch;
  // the 10 s offset below still is one.
  o.sender_stamp_tolerance_s = 5.0;
  // An injected loop clock far from CLOCK_MONOTONIC: the mapping must use it.
  o.loop_clock = [] { return MonotonicSeconds() + 1000.0; };
  Connected c(o);
  ASSERT_TRUE(c.accepted);
  std::mt19937_64 rng = testing::MakeRng(3);
  // Acquired 50 ms before sending (a tracker's pipeline delay).
  const double sent = RealtimeSeconds();
  ASSERT_TRUE(c.server.Send(TransformMsg("DeviceToTracker", RandomPose(rng), sent - 0.05)));
  WaitForFrame(c.source, TrackedBody::kDevice, 1);
  const double seen = RealtimeSeconds();
  IgtlPoseSample sample;
  ASSERT_EQ(c.source.LatestSample(TrackedBody::kDevice, 1e300, &sample), HwStatus::kOk);
  EXPECT_GT(sample.receive_time_s, MonotonicSeconds() + 999.0);
  // age = 0.05 s + the transport delay, which lies within [sent, seen].
  const double age = sample.receive_time_s - sample.pose.stamp_s;
  EXPECT_GE(age, 0.05 - 1e-4);
  EXPECT_LE(age, 0.05 + (seen - sent) + 1e-4);
  // A sender clock 10 s off is rejected: receive time is used and counted.
  ASSERT_TRUE(
      c.server.Send(TransformMsg("DeviceToTracker", RandomPose(rng), RealtimeSeconds() - 10.0)));
  WaitForFrame(c.source, TrackedBody::kDevice, 2);
  ASSERT_EQ(c.source.LatestSample(TrackedBody::kDevice, 1e300, &sample), HwStatus::kOk);
  EXPECT_EQ(sample.pose.stamp_s, sample.receive_time_s);
  // No stamp at all: also a fallback.
  ASSERT_TRUE(c.server.Send(TransformMsg("DeviceToTracker", RandomPose(rng), 0.0)));
  WaitForFrame(c.source, TrackedBody::kDevice, 3);
  EXPECT_EQ(c.source.stats().clock_mismatches, 2u);
}

TEST(IgtlTrackerSource, TdataEndToEndWithOcclusion) {
  Connected c(Options(0));
  ASSERT_TRUE(c.accepted);
  std::mt19937_64 rng = testing::MakeRng(4);
  const Pose d1 = RandomPose(rng), b1 = RandomPose(rng), u = RandomPose(rng);
  ASSERT_TRUE(c.server.Send(
      TdataMsg({{"DeviceToTracker", d1}, {"ReferenceToTracker", b1}, {"Unknown", u}})));
  ExpectPose(WaitForFrame(c.source, TrackedBody::kDevice, 1), d1);
  ExpectPose(WaitForFrame(c.source, TrackedBody::kBone, 1), b1);
  // Next frame: the device marker is occluded (the protocol omits it).
  const Pose b2 = RandomPose(rng);
  ASSERT_TRUE(c.server.Send(TdataMsg({{"ReferenceToTracker", b2}})));
  ExpectPose(WaitForFrame(c.source, TrackedBody::kBone, 2), b2);
  const TrackedPose d2 = WaitForFrame(c.source, TrackedBody::kDevice, 2);
  EXPECT_FALSE(d2.visible);
  EXPECT_TRUE(testing::CompareMatrices(d2.X_WM.matrix(), Eigen::Matrix4d::Identity(), 0.0));
  // Same stamp as the bone frame of the same message.
  TrackedPose b;
  ASSERT_EQ(c.source.Latest(TrackedBody::kBone, 1e300, &b), HwStatus::kOk);
  EXPECT_EQ(d2.stamp_s, b.stamp_s);
  // Visible again.
  const Pose d3 = RandomPose(rng);
  ASSERT_TRUE(c.server.Send(TdataMsg({{"DeviceToTracker", d3}, {"ReferenceToTracker", b2}})));
  ExpectPose(WaitForFrame(c.source, TrackedBody::kDevice, 3), d3);
  // The pointer was never in a TDATA message: still no data.
  TrackedPose pose;
  EXPECT_EQ(c.source.Latest(TrackedBody::kPointer, 1e300, &pose), HwStatus::kNoData);
  const IgtlTrackerStats s = c.source.stats();
  EXPECT_EQ(s.tdata_messages, 3u);
  EXPECT_EQ(s.unmapped_names, 1u);
  EXPECT_EQ(s.malformed_total(), 0u);
}

TEST(IgtlTrackerSource, TdataAbsenceIgnoredWhenConfigured) {
  IgtlTrackerOptions o = Options(0);
  o.tdata_absence_is_occlusion = false;
  Connected c(o);
  ASSERT_TRUE(c.accepted);
  std::mt19937_64 rng = testing::MakeRng(5);
  ASSERT_TRUE(c.server.Send(
      TdataMsg({{"DeviceToTracker", RandomPose(rng)}, {"ReferenceToTracker", RandomPose(rng)}})));
  WaitForFrame(c.source, TrackedBody::kDevice, 1);
  ASSERT_TRUE(c.server.Send(TdataMsg({{"ReferenceToTracker", RandomPose(rng)}})));
  WaitForFrame(c.source, TrackedBody::kBone, 2);
  TrackedPose d;
  ASSERT_EQ(c.source.Latest(TrackedBody::kDevice, 1e300, &d), HwStatus::kOk);
  EXPECT_EQ(d.sequence, 1u);
  EXPECT_TRUE(d.visible);
}

// Header version 2 as PLUS sends it: status metadata and long device names.
TEST(IgtlTrackerSource, Version2MetadataStatusAndLongNames) {
  IgtlTrackerOptions o = Options(0);
  o.bodies = {{"DeviceMarkerToTracker", TrackedBody::kDevice},  // 21 characters
              {"ReferenceToTracker", TrackedBody::kBone}};
  Connected c(o);
  ASSERT_TRUE(c.accepted);
  std::mt19937_64 rng = testing::MakeRng(6);
  const Pose d1 = RandomPose(rng);
  const std::vector<std::uint8_t> content = TransformContent(d1);
  auto transform = [&](std::string_view status, bool long_name_metadata) {
    std::vector<std::pair<std::string_view, std::string_view>> meta = {{"TransformStatus", status}};
    if (long_name_metadata) meta.push_back({"IGTL_DEVICE_NAME", "DeviceMarkerToTracker"});
    oigtl::OutgoingMessage m;
    m.version = 2;
    m.type = "TRANSFORM";
    m.device_name = "DeviceMarkerToTracke";  // PLUS truncates to 20
    m.content = content;
    m.metadata = meta;
    return oigtl::EncodeMessage(m);
  };
  ASSERT_TRUE(c.server.SendRaw(transform("OK", true)));
  ExpectPose(WaitForFrame(c.source, TrackedBody::kDevice, 1), d1);
  ASSERT_TRUE(c.server.SendRaw(transform("INVALID", true)));
  EXPECT_FALSE(WaitForFrame(c.source, TrackedBody::kDevice, 2).visible);
  // Without IGTL_DEVICE_NAME the 20-character truncation still matches.
  ASSERT_TRUE(c.server.SendRaw(transform("OK", false)));
  ExpectPose(WaitForFrame(c.source, TrackedBody::kDevice, 3), d1);

  // TDATA with per-element status keyed by the full name.
  auto tdata = TdataMsg({{"DeviceMarkerToTracke", d1}, {"ReferenceToTracker", d1}});
  tdata->Pack();
  const auto* body = static_cast<const std::uint8_t*>(tdata->GetPackBodyPointer());
  const std::vector<std::uint8_t> tcontent(body, body + tdata->GetPackBodySize());
  const std::pair<std::string_view, std::string_view> meta[] = {
      {"DeviceMarkerToTrackerStatus", "OUT_OF_VIEW"}, {"ReferenceToTrackerStatus", "OK"}};
  oigtl::OutgoingMessage m;
  m.version = 2;
  m.type = "TDATA";
  m.device_name = "TDATA_2Elem";
  m.content = tcontent;
  m.metadata = meta;
  ASSERT_TRUE(c.server.SendRaw(oigtl::EncodeMessage(m)));
  ExpectPose(WaitForFrame(c.source, TrackedBody::kBone, 1), d1);
  EXPECT_FALSE(WaitForFrame(c.source, TrackedBody::kDevice, 4).visible);
  EXPECT_EQ(c.source.stats().malformed_total(), 0u);
}

TEST(IgtlTrackerSource, SendsStartTdataOnConnect) {
  IgtlTrackerOptions o = Options(0);
  o.start_tdata_resolution_ms = 50;
  Connected c(o);
  ASSERT_TRUE(c.accepted);
  // Read the client's request with the library, as a TDATA server would.
  auto header = igtl::MessageHeader::New();
  header->InitPack();
  ASSERT_EQ(c.server.client()->Receive(header->GetPackPointer(), header->GetPackSize()),
            header->GetPackSize());
  header->Unpack();
  EXPECT_STREQ(header->GetDeviceType(), "STT_TDATA");
  auto stt = igtl::StartTrackingDataMessage::New();
  stt->SetMessageHeader(header);
  stt->AllocatePack();
  ASSERT_EQ(c.server.client()->Receive(stt->GetPackBodyPointer(), stt->GetPackBodySize()),
            stt->GetPackBodySize());
  EXPECT_TRUE(stt->Unpack(1) & igtl::MessageHeader::UNPACK_BODY);  // CRC checked
  EXPECT_EQ(stt->GetResolution(), 50);
}

TEST(IgtlTrackerSource, ReconnectsAfterServerDropsConnection) {
  Connected c(Options(0));
  ASSERT_TRUE(c.accepted);
  std::mt19937_64 rng = testing::MakeRng(7);
  ASSERT_TRUE(c.server.Send(TransformMsg("DeviceToTracker", RandomPose(rng))));
  WaitForFrame(c.source, TrackedBody::kDevice, 1);
  for (int round = 2; round <= 4; ++round) {
    c.server.CloseClient();
    ASSERT_TRUE(WaitFor([&] { return !c.source.stats().connected; }));
    // The last pose stays available (and goes stale) while disconnected.
    TrackedPose pose;
    EXPECT_EQ(c.source.Latest(TrackedBody::kDevice, 1e300, &pose), HwStatus::kOk);
    ASSERT_TRUE(c.server.Accept()) << "round " << round;
    const Pose p = RandomPose(rng);
    ASSERT_TRUE(c.server.Send(TransformMsg("DeviceToTracker", p)));
    const TrackedPose f = WaitForFrame(c.source, TrackedBody::kDevice, round);
    EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(round));  // sequence keeps increasing
    ExpectPose(f, p);
  }
  const IgtlTrackerStats s = c.source.stats();
  EXPECT_EQ(s.connects, 4u);
  EXPECT_EQ(s.disconnects, 3u);
  EXPECT_EQ(s.malformed_total(), 0u);
}

TEST(IgtlTrackerSource, ConnectsOnceServerComesUp) {
  TestServer server(TestServer::Mode::kReserved);  // the port is ours, connects are refused
  ASSERT_GT(server.port(), 0);
  IgtlTrackerSource source(Options(server.port()));
  source.Start();
  ASSERT_TRUE(WaitFor([&] { return source.stats().connect_failures >= 3; }))
      << source.stats().last_error;
  EXPECT_FALSE(source.stats().connected);
  ASSERT_TRUE(server.Listen());
  ASSERT_TRUE(server.Accept());
  std::mt19937_64 rng = testing::MakeRng(8);
  const Pose p = RandomPose(rng);
  ASSERT_TRUE(server.Send(TransformMsg("ReferenceToTracker", p)));
  ExpectPose(WaitForFrame(source, TrackedBody::kBone, 1), p);
  source.Stop();
  EXPECT_FALSE(source.stats().connected);
  source.Stop();  // idempotent
}

TEST(IgtlTrackerSource, IdleConnectionIsDropped) {
  IgtlTrackerOptions o = Options(0);
  o.idle_timeout_s = 0.1;
  Connected c(o);
  ASSERT_TRUE(c.accepted);
  ASSERT_TRUE(WaitFor([&] { return c.source.stats().idle_timeouts >= 1; }));
  // The client came back. It drops this connection too after 0.1 s of
  // silence, so a test thread stalled that long sends into a dropped
  // connection: accept and send again until the frame arrives.
  std::mt19937_64 rng = testing::MakeRng(9);
  const auto message = TransformMsg("DeviceToTracker", RandomPose(rng));
  TrackedPose pose;
  const bool delivered = WaitFor([&] {
    return c.server.Accept() && c.server.Send(message) &&
           WaitFor(
               [&] { return c.source.Latest(TrackedBody::kDevice, 1e300, &pose) == HwStatus::kOk; },
               1.0);
  });
  EXPECT_TRUE(delivered) << c.source.stats().last_error;
  EXPECT_GE(c.source.stats().connects, 2u);
}

// Malformed input is counted; a message with intact framing is dropped alone,
// a garbage header costs a reconnect. Never a crash, and valid data resumes.
TEST(IgtlTrackerSource, MalformedInputIsCountedAndSurvived) {
  IgtlTrackerOptions o = Options(0);
  o.max_parsed_body_bytes = 1024;
  Connected c(o);
  ASSERT_TRUE(c.accepted);
  std::mt19937_64 rng = testing::MakeRng(10);
  std::uint64_t seq = 0;
  auto expect_still_receiving = [&](const char* after) {
    const Pose p = RandomPose(rng);
    ASSERT_TRUE(c.server.Send(TransformMsg("DeviceToTracker", p))) << after;
    ExpectPose(WaitForFrame(c.source, TrackedBody::kDevice, ++seq), p);
  };
  auto valid = [&] {
    auto m = TransformMsg("DeviceToTracker", RandomPose(rng));
    m->Pack();
    const auto* b = static_cast<const std::uint8_t*>(m->GetPackPointer());
    return std::vector<std::uint8_t>(b, b + m->GetPackSize());
  };
  auto encode = [](std::string_view type, std::vector<std::uint8_t> content) {
    oigtl::OutgoingMessage m;
    m.type = type;
    m.device_name = "DeviceToTracker";
    m.content = content;
    return oigtl::EncodeMessage(m);
  };
  expect_still_receiving("start");

  std::vector<std::uint8_t> bad_crc = valid();
  bad_crc[oigtl::kHeaderSize + 3] ^= 0x01;
  ASSERT_TRUE(c.server.SendRaw(bad_crc));
  expect_still_receiving("bad CRC");
  EXPECT_EQ(c.source.stats().crc_errors, 1u);

  ASSERT_TRUE(c.server.SendRaw(encode("TDATA", std::vector<std::uint8_t>(69, 0x41))));
  ASSERT_TRUE(c.server.SendRaw(encode("TRANSFORM", std::vector<std::uint8_t>(47, 0))));
  std::vector<std::uint8_t> nan_content = TransformContent(RandomPose(rng));
  nan_content[0] = 0x7F;
  nan_content[1] = 0xC0;
  ASSERT_TRUE(c.server.SendRaw(encode("TRANSFORM", nan_content)));
  ASSERT_TRUE(c.server.SendRaw(encode("TDATA", std::vector<std::uint8_t>(2100, 0))));  // > 1024
  expect_still_receiving("bad bodies");
  EXPECT_EQ(c.source.stats().malformed_bodies, 4u);

  // A scaled (non-rigid) matrix is rejected, not published.
  Pose scaled = RandomPose(rng);
  scaled.R *= 1.5;
  ASSERT_TRUE(c.server.Send(TransformMsg("DeviceToTracker", scaled)));
  expect_still_receiving("non-rigid");
  EXPECT_EQ(c.source.stats().rejected_poses, 1u);
  // So is a translation no tracker measures (float32 allows 3e38 mm).
  Pose far = RandomPose(rng);
  far.p = Eigen::Vector3d(0, 2e4, 0);
  ASSERT_TRUE(c.server.Send(TransformMsg("DeviceToTracker", far)));
  expect_still_receiving("far");
  EXPECT_EQ(c.source.stats().rejected_poses, 2u);

  // Unknown types (e.g. a 100 kB IMAGE) are skipped by size.
  ASSERT_TRUE(c.server.SendRaw(encode("IMAGE", std::vector<std::uint8_t>(100000, 0x55))));
  ASSERT_TRUE(c.server.SendRaw(encode("STATUS", std::vector<std::uint8_t>(30, 0))));
  expect_still_receiving("unknown types");
  EXPECT_EQ(c.source.stats().ignored_messages, 2u);
  EXPECT_EQ(c.source.stats().connects, 1u);  // all of the above kept the connection

  // Garbage where a header should be: the client resets the connection.
  std::vector<std::uint8_t> garbage(oigtl::kHeaderSize);
  for (auto& byte : garbage) byte = static_cast<std::uint8_t>(rng());
  garbage[0] = 0x47;  // version 0x47xx
  ASSERT_TRUE(c.server.SendRaw(garbage));
  ASSERT_TRUE(c.server.Accept());
  expect_still_receiving("garbage header");
  EXPECT_EQ(c.source.stats().malformed_headers, 1u);
  EXPECT_EQ(c.source.stats().connects, 2u);

  // A message cut off by the connection closing.
  std::vector<std::uint8_t> cut = valid();
  cut.resize(oigtl::kHeaderSize + 20);
  ASSERT_TRUE(c.server.SendRaw(cut));
  c.server.CloseClient();
  ASSERT_TRUE(c.server.Accept());
  expect_still_receiving("truncated");
  EXPECT_EQ(c.source.stats().truncated_messages, 1u);

  const IgtlTrackerStats s = c.source.stats();
  EXPECT_EQ(s.malformed_total(), 7u);
  EXPECT_FALSE(s.last_error.empty());
}

// TCP does not keep message boundaries: several messages may arrive in one
// segment and one message in many. Both must give the same poses.
TEST(IgtlTrackerSource, ReassemblesCoalescedAndSplitMessages) {
  Connected c(Options(0));
  ASSERT_TRUE(c.accepted);
  std::mt19937_64 rng = testing::MakeRng(14);
  const Pose d1 = RandomPose(rng), d2 = RandomPose(rng), d3 = RandomPose(rng), b1 = RandomPose(rng);
  auto status = igtl::StatusMessage::New();
  status->SetCode(igtl::StatusMessage::STATUS_OK);
  status->SetStatusString("ready");
  std::vector<std::uint8_t> burst;
  for (const std::vector<std::uint8_t>& m :
       {Packed(TransformMsg("DeviceToTracker", d1)), Packed(status),
        Packed(TdataMsg({{"ReferenceToTracker", b1}, {"DeviceToTracker", d2}})),
        Packed(TransformMsg("DeviceToTracker", d3))}) {
    burst.insert(burst.end(), m.begin(), m.end());
  }
  ASSERT_TRUE(c.server.SendRaw(burst));  // one send: usually one segment
  ExpectPose(WaitForFrame(c.source, TrackedBody::kDevice, 3), d3);
  ExpectPose(WaitForFrame(c.source, TrackedBody::kBone, 1), b1);

  // One message in pieces: a partial header, the rest of it with part of the
  // body, then single bytes, each send given time to be read alone.
  const Pose d4 = RandomPose(rng);
  const std::vector<std::uint8_t> m = Packed(TransformMsg("DeviceToTracker", d4));
  std::vector<std::size_t> cuts = {1, 30, oigtl::kHeaderSize + 7};
  for (std::size_t i = cuts.back() + 1; i <= m.size(); ++i) cuts.push_back(i);
  std::size_t at = 0;
  for (const std::size_t cut : cuts) {
    ASSERT_TRUE(c.server.SendRaw(std::vector<std::uint8_t>(m.begin() + at, m.begin() + cut)));
    at = cut;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  ExpectPose(WaitForFrame(c.source, TrackedBody::kDevice, 4), d4);
  const IgtlTrackerStats s = c.source.stats();
  EXPECT_EQ(s.messages, 5u);
  EXPECT_EQ(s.transform_messages, 3u);
  EXPECT_EQ(s.tdata_messages, 1u);
  EXPECT_EQ(s.ignored_messages, 1u);
  EXPECT_EQ(s.malformed_total(), 0u);
  EXPECT_EQ(s.connects, 1u);
}

// Random bytes streamed at the client: it must survive and reconnect.
TEST(IgtlTrackerSource, RandomByteStreamsNeverCrash) {
  Connected c(Options(0));
  ASSERT_TRUE(c.accepted);
  std::mt19937_64 rng = testing::MakeRng(11);
  for (int round = 0; round < 20; ++round) {
    std::vector<std::uint8_t> junk(1 + rng() % 4000);
    for (auto& byte : junk) byte = static_cast<std::uint8_t>(rng());
    if (round % 2 == 0) {
      // Start with a plausible header so the body paths are exercised too.
      oigtl::OutgoingMessage m;
      m.type = round % 4 == 0 ? "TDATA" : "TRANSFORM";
      m.device_name = "DeviceToTracker";
      const std::vector<std::uint8_t> valid = oigtl::EncodeMessage(m);
      std::copy(valid.begin(), valid.begin() + oigtl::kHeaderSize - 16, junk.begin());
      junk.resize(std::max(junk.size(), oigtl::kHeaderSize));
    }
    ASSERT_TRUE(c.server.SendRaw(junk));
    c.server.CloseClient();
    ASSERT_TRUE(c.server.Accept()) << "round " << round;
  }
  const Pose p = RandomPose(rng);
  ASSERT_TRUE(c.server.Send(TransformMsg("DeviceToTracker", p)));
  TrackedPose pose;
  ASSERT_TRUE(WaitFor([&] {
    return c.source.Latest(TrackedBody::kDevice, 1e300, &pose) == HwStatus::kOk && pose.visible &&
           pose.X_WM.translation().isApprox(p.p, 1e-5);
  }));
  EXPECT_GE(c.source.stats().connects, 21u);
}

TEST(IgtlTrackerSource, LatestNoAlloc) {
  Connected c(Options(0));
  ASSERT_TRUE(c.accepted);
  std::mt19937_64 rng = testing::MakeRng(12);
  ASSERT_TRUE(c.server.Send(
      TdataMsg({{"DeviceToTracker", RandomPose(rng)}, {"ReferenceToTracker", RandomPose(rng)}})));
  WaitForFrame(c.source, TrackedBody::kBone, 1);
  // Keep the receive thread publishing while the loop reads.
  std::atomic<bool> done{false};
  std::thread sender([&] {
    std::mt19937_64 r = testing::MakeRng(13);
    for (int i = 0; i < 200 && !done; ++i) {
      c.server.Send(TdataMsg({{"DeviceToTracker", RandomPose(r)}}));
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  TrackedPose pose;
  IgtlPoseSample sample;
  int ok = 0;
  {
    testing::AllocationCounter counter;
    for (int i = 0; i < 20000; ++i) {
      ok += c.source.Latest(TrackedBody::kDevice, 1e300, &pose) == HwStatus::kOk;
      ok += c.source.LatestSample(TrackedBody::kBone, 1e300, &sample) == HwStatus::kOk;
      ok += c.source.Latest(TrackedBody::kPointer, 1e300, &pose) == HwStatus::kOk;  // kNoData
    }
    EXPECT_EQ(counter.count(), 0u);
  }
  done = true;
  sender.join();
  EXPECT_EQ(ok, 40000);
}

TEST(IgtlTrackerSource, StopWhileConnectingOrConnectedReturns) {
  TestServer server(TestServer::Mode::kReserved);
  ASSERT_GT(server.port(), 0);
  IgtlTrackerOptions o = Options(server.port());
  o.reconnect_min_backoff_s = 5.0;  // Stop() must interrupt the backoff sleep
  o.reconnect_max_backoff_s = 5.0;
  IgtlTrackerSource source(o);
  source.Start();
  ASSERT_TRUE(WaitFor([&] { return source.stats().connect_failures >= 1; }));
  source.Stop();
  // Restart against a live server, then stop while connected and idle.
  ASSERT_TRUE(server.Listen());
  source.Start();
  ASSERT_TRUE(server.Accept());
  ASSERT_TRUE(WaitFor([&] { return source.stats().connected; }));
  source.Stop();
  EXPECT_THROW(
      {
        source.Start();
        source.Start();
      },
      atc::Error);
}

TEST(IgtlTrackerSource, ValidateNamesFieldAndRule) {
  auto expect_throw = [](IgtlTrackerOptions o, const std::string& field) {
    try {
      IgtlTrackerSource source(std::move(o));
      ADD_FAILURE() << "no throw for " << field;
    } catch (const atc::Error& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  IgtlTrackerOptions o = Options(18944);
  EXPECT_NO_THROW(IgtlTrackerSource{o});
  o.port = 0;
  expect_throw(o, "port");
  o = Options(18944);
  o.bodies.clear();
  expect_throw(o, "bodies");
  o = Options(18944);
  o.bodies.push_back({"DeviceToTracker", TrackedBody::kBone});
  expect_throw(o, "bodies[3].name");
  o = Options(18944);
  o.bodies[0].name.clear();
  expect_throw(o, "bodies[0].name");
  o = Options(18944);
  o.assumed_latency_s = -1.0;
  expect_throw(o, "assumed_latency_s");
  o = Options(18944);
  o.reconnect_max_backoff_s = 0.001;
  expect_throw(o, "reconnect_max_backoff_s");
  o = Options(18944);
  o.outgoing_header_version = 3;
  expect_throw(o, "outgoing_header_version");
  o = Options(18944);
  o.max_translation_mm = 0.0;
  expect_throw(o, "max_translation_mm");
  o = Options(18944);
  o.max_parsed_body_bytes = 10;
  expect_throw(o, "max_parsed_body_bytes");
  o = Options(18944);
  o.host.clear();
  expect_throw(o, "host");
}

TEST(IgtlTrackerSource, Describe) {
  IgtlTrackerSource source(Options(18944));
  EXPECT_EQ(source.Describe(),
            "openigtlink://127.0.0.1:18944 (device<-DeviceToTracker, bone<-ReferenceToTracker, "
            "pointer<-StylusTipToTracker)");
}

}  // namespace
}  // namespace atc::hw
