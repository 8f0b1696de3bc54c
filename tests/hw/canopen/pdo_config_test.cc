// PDO configuration: the CiA 301 sequence frame by frame, read-back, and the
// simulated drive's enforcement of the procedure.
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/hw/canopen_master.h"
#include "atc/hw/inprocess_can_bus.h"
#include "atc/hw/simulated_ds402_node.h"

#include "hw/fake_responder.h"

namespace atc::hw {
namespace {

using testing::DictionaryServer;
using testing::FakeResponder;

constexpr std::uint8_t kNode = 3;
const CanopenMasterOptions kMasterOptions{0.1, 2, 0.05, 0};  // Generous for loaded CI.

PdoConfig Tpdo1() {
  PdoConfig c;
  c.rpdo = false;
  c.number = 1;
  c.transmission_type = 1;
  c.mapping = {{0x6041, 0, 16}, {0x6064, 0, 32}};
  return c;
}

// A master on an in-process bus and node kNode answering its SDOs from a
// DictionaryServer; `mutate`, when given, alters what the node stores (it is
// set before the node answers anything).
struct DictionaryRig {
  using Mutate = decltype(DictionaryServer::mutate);
  explicit DictionaryRig(Mutate mutate = {}) : dict(MakeDictionary(std::move(mutate))) {}
  // The SDO requests the node received (COB-ID 0x600 + node), as text.
  std::vector<std::string> SdoRequests() const {
    std::vector<std::string> got;
    for (const CanFrame& f : server.FramesWithId(0x603)) got.push_back(ToString(f));
    return got;
  }

  InProcessCanBus bus;
  std::unique_ptr<CanTransport> endpoint{bus.CreateEndpoint("master")};
  std::shared_ptr<DictionaryServer> dict;
  FakeResponder server{bus.CreateEndpoint("node"),
                       [d = dict](const CanFrame& f) { return d->Handle(f); }};
  CanopenMaster master{endpoint.get(), kMasterOptions};

 private:
  static std::shared_ptr<DictionaryServer> MakeDictionary(Mutate mutate) {
    auto dict = std::make_shared<DictionaryServer>(kNode);
    dict->mutate = std::move(mutate);
    return dict;
  }
};

TEST(PdoConfig, SequenceFrameByFrameAndReadBack) {
  DictionaryRig rig;
  rig.master.ConfigurePdo(kNode, Tpdo1());
  const std::vector<std::string> got = rig.SdoRequests();
  const std::vector<std::string> expected = {
      // 1. disable (bit 31 of the COB-ID)
      "603#2300180183010080",
      // 2. communication parameters: transmission type, inhibit time, event timer
      "603#2F00180201000000",
      "603#2B00180300000000",
      "603#2B00180500000000",
      // 3. mapping count 0, 4. entries, 5. count
      "603#2F001A0000000000",
      "603#23001A0110004160",
      "603#23001A0220006460",
      "603#2F001A0002000000",
      // 6. enable
      "603#2300180183010000",
      // read-back: COB-ID, then the whole PDO
      "603#4000180100000000",
      "603#4000180100000000",
      "603#4000180200000000",
      "603#4000180300000000",
      "603#4000180500000000",
      "603#40001A0000000000",
      "603#40001A0100000000",
      "603#40001A0200000000",
  };
  EXPECT_EQ(got, expected);
  const PdoConfig back = rig.master.ReadPdo(kNode, false, 1);
  EXPECT_TRUE(back.enabled);
  EXPECT_EQ(back.cob_id, 0x183u);
  EXPECT_EQ(back.mapping, Tpdo1().mapping);
  EXPECT_EQ(back.data_bytes(), 6);
}

TEST(PdoConfig, RpdoSequenceAndDisableOnly) {
  DictionaryRig rig;
  PdoConfig off;
  off.rpdo = true;
  off.number = 2;
  off.enabled = false;
  rig.master.ConfigurePdo(kNode, off);
  const std::vector<std::string> got = rig.SdoRequests();
  const std::vector<std::string> expected = {"603#2301140103030080", "603#4001140100000000"};
  EXPECT_EQ(got, expected);
}

TEST(PdoConfig, ReadBackMismatchIsRefused) {
  // A drive that silently truncates the second mapping entry to 16 bits.
  DictionaryRig rig([](std::uint16_t index, std::uint8_t sub, std::uint32_t v) {
    return index == 0x1A00 && sub == 2 ? (v & 0xFFFFFF00u) | 16u : v;
  });
  try {
    rig.master.ConfigurePdo(kNode, Tpdo1());
    FAIL() << "expected a throw";
  } catch (const atc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("node 3: TPDO1 read-back mapping differs"),
              std::string::npos)
        << e.what();
  }
}

TEST(PdoConfig, InvalidConfigurationsAreRejectedBeforeTheBus) {
  InProcessCanBus bus;
  auto endpoint = bus.CreateEndpoint("master");
  CanopenMaster master(endpoint.get(), kMasterOptions);
  PdoConfig c = Tpdo1();
  c.mapping.push_back({0x6064, 0, 32});  // 10 bytes.
  EXPECT_THROW(master.ConfigurePdo(kNode, c), atc::Error);
  c = Tpdo1();
  c.number = 5;
  EXPECT_THROW(master.ConfigurePdo(kNode, c), atc::Error);
  c = Tpdo1();
  c.mapping[0].bits = 12;
  EXPECT_THROW(master.ConfigurePdo(kNode, c), atc::Error);
}

class SimulatedNodePdoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SimulatedDs402NodeOptions o;
    o.node_id = kNode;
    node_ = std::make_unique<SimulatedDs402Node>(bus_.CreateEndpoint("node"), o);
    node_->Start();
    const std::uint64_t before = master_.node(kNode).boot_ups;
    ASSERT_TRUE(master_.WaitForBootUp(kNode, before, 1.0));
  }
  InProcessCanBus bus_;
  std::unique_ptr<CanTransport> endpoint_{bus_.CreateEndpoint("master")};
  CanopenMaster master_{endpoint_.get(), kMasterOptions};
  std::unique_ptr<SimulatedDs402Node> node_;
};

TEST_F(SimulatedNodePdoTest, ConfiguresAndReadsBack) {
  master_.ConfigurePdo(kNode, Tpdo1());
  const PdoConfig back = master_.ReadPdo(kNode, false, 1);
  EXPECT_EQ(back.mapping, Tpdo1().mapping);
  EXPECT_EQ(back.transmission_type, 1);
}

TEST_F(SimulatedNodePdoTest, DriveEnforcesTheProcedure) {
  // Mapping changes while the PDO is enabled are refused.
  std::uint8_t zero = 0;
  SdoResult r = master_.Download(kNode, 0x1A00, 0, &zero, 1);
  EXPECT_EQ(r.status, SdoStatus::kAbort);
  EXPECT_EQ(r.abort_code, canopen::kSdoAbortParamIncompatible);
  // Disabled, but entries only while the count is 0.
  master_.WriteU32(kNode, 0x1800, 1, 0x80000183u);
  std::uint8_t w[4];
  canopen::PutU32(w, 0x60640020u);
  r = master_.Download(kNode, 0x1A00, 2, w, 4);
  EXPECT_EQ(r.abort_code, canopen::kSdoAbortParamIncompatible);
  master_.WriteU8(kNode, 0x1A00, 0, 0);
  // An object that does not exist, or a wrong length, cannot be mapped.
  canopen::PutU32(w, 0x60640010u);
  EXPECT_EQ(master_.Download(kNode, 0x1A00, 1, w, 4).abort_code, canopen::kSdoAbortNotMappable);
  canopen::PutU32(w, 0x12340020u);
  EXPECT_EQ(master_.Download(kNode, 0x1A00, 1, w, 4).abort_code, canopen::kSdoAbortNoObject);
  // The statusword cannot be received by the drive (RPDO).
  master_.WriteU32(kNode, 0x1400, 1, 0x80000203u);
  master_.WriteU8(kNode, 0x1600, 0, 0);
  canopen::PutU32(w, 0x60410010u);
  EXPECT_EQ(master_.Download(kNode, 0x1600, 1, w, 4).abort_code, canopen::kSdoAbortNotMappable);
  // Nine entries is one too many.
  std::uint8_t nine = 9;
  EXPECT_EQ(master_.Download(kNode, 0x1A00, 0, &nine, 1).abort_code, canopen::kSdoAbortValueHigh);
}

}  // namespace
}  // namespace atc::hw
