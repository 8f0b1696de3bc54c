// The live view for 3D Slicer, read by libOpenIGTLink's own client on
// loopback (as SlicerOpenIGTLink reads it): the constraint mesh first as
// POLYDATA, then TRANSFORM home and target, STRING state and STATUS, with the
// CRC checked by the library; the safe state shows as DISABLED; a viewer that
// disconnects does not disturb the next one.
#include <chrono>
#include <cstring>
#include <string>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/control/modes.h"
#include "atc/hw/igtl_live_view.h"
#include "atc/pipeline/atc_pipeline.h"

#include "utils/error_of.h"
#include <openigtlink/igtlClientSocket.h>
#include <openigtlink/igtlMessageHeader.h>
#include <openigtlink/igtlPolyDataMessage.h>
#include <openigtlink/igtlStatusMessage.h>
#include <openigtlink/igtlStringMessage.h>
#include <openigtlink/igtlTransformMessage.h>

// libOpenIGTLink's own POLYDATA unpacking (the client side of this test, not
// the live view) leaks the small info arrays igtl_polydata_alloc_info makes;
// LeakSanitizer is told to ignore that one library function here.
extern "C" const char* __lsan_default_suppressions() { return "leak:igtl_polydata_alloc_info\n"; }

namespace atc::hw {
namespace {

using ::testing::HasSubstr;

geometry::TriangleMesh TwoTriangles() {
  geometry::TriangleMesh m;
  // Far from the origin, as a plan in a bone frame is.
  m.vertices = {
      {100.0, 200.0, 300.0}, {110.0, 200.0, 300.0}, {110.0, 210.0, 300.0}, {100.0, 210.0, 300.5}};
  m.faces = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

pipeline::TelemetryRecord Record(double x, pipeline::SafeCause cause) {
  pipeline::TelemetryRecord r;
  r.home_K[0] = x;
  r.home_K[1] = 205.0;
  r.home_K[2] = 301.25;
  r.target_K[0] = x;
  r.target_K[1] = 205.0;
  r.target_K[2] = 303.0;
  r.spindle_rpm = cause == pipeline::SafeCause::kNone ? 55000.0 : 0.0;
  r.powered = cause == pipeline::SafeCause::kNone ? 1 : 0;
  r.mode = static_cast<std::uint8_t>(control::Mode::kEm);
  r.safe_cause = static_cast<std::uint8_t>(cause);
  return r;
}

// Receives one message; checks the CRC through the library's Unpack.
struct Received {
  std::string type, device;
  igtl::MessageBase::Pointer message;
};

Received ReceiveOne(igtl::ClientSocket* socket) {
  igtl::MessageHeader::Pointer header = igtl::MessageHeader::New();
  header->InitPack();
  const int got = socket->Receive(header->GetPackPointer(), header->GetPackSize());
  if (got != header->GetPackSize()) return {};
  header->Unpack();
  Received r{header->GetDeviceType(), header->GetDeviceName(), nullptr};
  igtl::MessageBase::Pointer body;
  if (r.type == "POLYDATA") body = igtl::PolyDataMessage::New();
  if (r.type == "TRANSFORM") body = igtl::TransformMessage::New();
  if (r.type == "STRING") body = igtl::StringMessage::New();
  if (r.type == "STATUS") body = igtl::StatusMessage::New();
  if (body.IsNull()) return {};
  body->SetMessageHeader(header);
  body->AllocatePack();
  socket->Receive(body->GetPackBodyPointer(), body->GetPackBodySize());
  const int status = body->Unpack(1);
  EXPECT_TRUE(status & igtl::MessageHeader::UNPACK_BODY) << r.type << " failed its CRC";
  r.message = body;
  return r;
}

// Reads until a STATUS message of `device` arrives (one update's last
// message) and returns the update's messages.
std::vector<Received> ReceiveUpdate(igtl::ClientSocket* socket) {
  std::vector<Received> update;
  for (int i = 0; i < 64; ++i) {
    Received r = ReceiveOne(socket);
    if (r.message.IsNull()) break;
    update.push_back(r);
    if (r.type == "STATUS") break;
  }
  return update;
}

const Received* Find(const std::vector<Received>& u, const std::string& device) {
  for (const Received& r : u) {
    if (r.device == device) return &r;
  }
  return nullptr;
}

TEST(SlicerLiveView, ClientSeesTheMeshThenHomeTargetAndState) {
  LiveViewOptions options;
  options.port = 0;
  options.rate_hz = 200.0;
  IgtlLiveView view(options, {TwoTriangles()});
  view.Publish(Record(104.5, pipeline::SafeCause::kNone));

  igtl::ClientSocket::Pointer socket = igtl::ClientSocket::New();
  ASSERT_EQ(socket->ConnectToServer("127.0.0.1", view.port()), 0);
  socket->SetReceiveTimeout(5000);

  const Received mesh = ReceiveOne(socket);
  ASSERT_EQ(mesh.type, "POLYDATA");
  EXPECT_EQ(mesh.device, "ATC_Constraint");
  auto* poly = dynamic_cast<igtl::PolyDataMessage*>(mesh.message.GetPointer());
  ASSERT_NE(poly, nullptr);
  ASSERT_EQ(poly->GetPoints()->GetNumberOfPoints(), 4);
  igtlFloat32 p[3];
  poly->GetPoints()->GetPoint(3, p);
  EXPECT_FLOAT_EQ(p[0], 100.0f);
  EXPECT_FLOAT_EQ(p[1], 210.0f);
  EXPECT_FLOAT_EQ(p[2], 300.5f);
  ASSERT_EQ(poly->GetPolygons()->GetNumberOfCells(), 2u);
  igtlUint32 cell[3];
  poly->GetPolygons()->GetCell(1, cell);
  EXPECT_EQ(cell[0], 0u);
  EXPECT_EQ(cell[1], 2u);
  EXPECT_EQ(cell[2], 3u);

  const std::vector<Received> update = ReceiveUpdate(socket);
  const Received* home = Find(update, "ATC_Home");
  const Received* target = Find(update, "ATC_Target");
  const Received* text = Find(update, "ATC_State");
  const Received* status = Find(update, "ATC_Status");
  ASSERT_TRUE(home && target && text && status);
  igtl::Matrix4x4 m;
  dynamic_cast<igtl::TransformMessage*>(home->message.GetPointer())->GetMatrix(m);
  EXPECT_FLOAT_EQ(m[0][3], 104.5f);
  EXPECT_FLOAT_EQ(m[1][3], 205.0f);
  EXPECT_FLOAT_EQ(m[2][3], 301.25f);
  EXPECT_FLOAT_EQ(m[0][0], 1.0f);
  EXPECT_FLOAT_EQ(m[0][1], 0.0f);
  dynamic_cast<igtl::TransformMessage*>(target->message.GetPointer())->GetMatrix(m);
  EXPECT_FLOAT_EQ(m[2][3], 303.0f);
  const std::string state =
      dynamic_cast<igtl::StringMessage*>(text->message.GetPointer())->GetString();
  EXPECT_THAT(state, HasSubstr("mode=EM"));
  EXPECT_THAT(state, HasSubstr("rpm=55000"));
  EXPECT_THAT(state, HasSubstr("safe=none"));
  auto* st = dynamic_cast<igtl::StatusMessage*>(status->message.GetPointer());
  EXPECT_EQ(st->GetCode(), igtl::StatusMessage::STATUS_OK);

  // The safe state: STATUS DISABLED naming the cause, rpm 0.
  view.Publish(Record(104.5, pipeline::SafeCause::kStaleTracker));
  bool seen = false;
  for (int i = 0; i < 50 && !seen; ++i) {
    const std::vector<Received> u = ReceiveUpdate(socket);
    const Received* s = Find(u, "ATC_Status");
    ASSERT_NE(s, nullptr);
    auto* sm = dynamic_cast<igtl::StatusMessage*>(s->message.GetPointer());
    if (sm->GetCode() == igtl::StatusMessage::STATUS_DISABLED) {
      seen = true;
      EXPECT_STREQ(sm->GetErrorName(), pipeline::ToString(pipeline::SafeCause::kStaleTracker));
      const std::string t =
          dynamic_cast<igtl::StringMessage*>(Find(u, "ATC_State")->message.GetPointer())
              ->GetString();
      EXPECT_THAT(t, HasSubstr("rpm=0 powered=0"));
    }
  }
  EXPECT_TRUE(seen);
  socket->CloseSocket();
}

TEST(SlicerLiveView, ANewViewerAfterOneLeftGetsTheMeshAgain) {
  LiveViewOptions options;
  options.port = 0;
  options.rate_hz = 200.0;
  IgtlLiveView view(options, {TwoTriangles(), TwoTriangles()});
  view.Publish(Record(101.0, pipeline::SafeCause::kNone));
  for (int round = 0; round < 2; ++round) {
    igtl::ClientSocket::Pointer socket = igtl::ClientSocket::New();
    ASSERT_EQ(socket->ConnectToServer("127.0.0.1", view.port()), 0);
    socket->SetReceiveTimeout(5000);
    // Two meshes: numbered devices.
    EXPECT_EQ(ReceiveOne(socket).device, "ATC_Constraint_0");
    EXPECT_EQ(ReceiveOne(socket).device, "ATC_Constraint_1");
    EXPECT_NE(Find(ReceiveUpdate(socket), "ATC_Home"), nullptr);
    socket->CloseSocket();
  }
  EXPECT_GT(view.updates_sent(), 0u);
}

TEST(SlicerLiveView, RefusesBadOptionsAndABusyPort) {
  LiveViewOptions bad;
  bad.home_device = "a_device_name_over_twenty";
  EXPECT_THAT(::atc::testing::ErrorOf([&] { bad.Validate(); }),
              HasSubstr("home_device = 'a_device_name_over_twenty' must have 1 to 20"));
  bad = {};
  bad.bind_address = "localhost:1";
  EXPECT_THAT(::atc::testing::ErrorOf([&] { bad.Validate(); }),
              HasSubstr("bind_address = 'localhost:1' is not an IPv4 address"));

  LiveViewOptions first;
  first.port = 0;
  IgtlLiveView a(first, {TwoTriangles()});
  LiveViewOptions second;
  second.port = a.port();
  EXPECT_THAT(::atc::testing::ErrorOf([&] { IgtlLiveView b(second, {TwoTriangles()}); }),
              HasSubstr("cannot listen on 127.0.0.1:" + std::to_string(a.port())));
}

}  // namespace
}  // namespace atc::hw
