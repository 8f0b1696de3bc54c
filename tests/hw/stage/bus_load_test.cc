#include "atc/hw/bus_load.h"

#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/hw/technosoft_stage.h"

namespace atc::hw {
namespace {

TEST(BusLoad, FrameBits) {
  // hardware-anchors §0: SYNC 47..55, 6-byte PDO 95..115, 8-byte frame 111..135 bits.
  EXPECT_EQ(CanFrameBits(0).nominal, 47);
  EXPECT_EQ(CanFrameBits(0).worst, 55);
  EXPECT_EQ(CanFrameBits(1).nominal, 55);
  EXPECT_EQ(CanFrameBits(1).worst, 65);
  EXPECT_EQ(CanFrameBits(6).nominal, 95);
  EXPECT_EQ(CanFrameBits(6).worst, 115);
  EXPECT_EQ(CanFrameBits(8).nominal, 111);
  EXPECT_EQ(CanFrameBits(8).worst, 135);
  // 29-bit identifiers: 67 + 8n nominal, stuffing over 54 + 8n bits.
  EXPECT_EQ(CanFrameBits(0, true).nominal, 67);
  EXPECT_EQ(CanFrameBits(0, true).worst, 80);
  EXPECT_EQ(CanFrameBits(8, true).nominal, 131);
  EXPECT_EQ(CanFrameBits(8, true).worst, 160);
}

/// The stage without SYNC counter and echo: the figures of hardware-anchors §0.
TechnosoftStageOptions PlainCycle() {
  TechnosoftStageOptions o;
  o.sync_counter_overflow = 0;
  o.sync_echo_cycles = 0;
  return o;
}

TEST(BusLoad, StageCycleAt1kHzIs62To75Percent) {
  const TechnosoftStageOptions options = PlainCycle();
  const BusLoadReport r = ComputeBusLoad(StageBusTraffic(options));
  EXPECT_EQ(r.cycle_frames, 7);  // 1 SYNC + 3 RPDO + 3 TPDO.
  EXPECT_EQ(r.cycle_bits_nominal, 617);
  EXPECT_EQ(r.cycle_bits_worst, 745);
  EXPECT_NEAR(r.cycle_time_nominal_s, 617e-6, 1e-12);
  EXPECT_NEAR(r.cycle_time_worst_s, 745e-6, 1e-12);
  EXPECT_NEAR(r.cycle_load_nominal, 0.617, 1e-9);
  EXPECT_NEAR(r.cycle_load_worst, 0.745, 1e-9);
  EXPECT_GE(r.cycle_load_nominal, 0.615);
  EXPECT_LE(r.cycle_load_worst, 0.75);
  // Heartbeats: 3 nodes at 10 Hz and the master's at 50 Hz, 1 byte, 65 bits worst each.
  EXPECT_NEAR(r.background_load_worst, (30 + 50) * 65 / 1e6, 1e-12);
  EXPECT_NEAR(r.total_load_worst, 0.745 + 0.0052, 1e-9);
  EXPECT_NO_THROW(CheckBusLoad(r, 0.8));
  const std::string text = r.Format();
  EXPECT_NE(text.find("617..745 bits"), std::string::npos) << text;
  EXPECT_NE(text.find("cycle 61.7..74.5 %"), std::string::npos) << text;
}

TEST(BusLoad, SpindleOutputFitsTheBudgetAt1kHz) {
  // The defaults: SYNC counter and its echo on, with the spindle output.
  TechnosoftStageOptions options;
  options.spindle.enabled = true;
  options.spindle.node = 1;
  const BusLoadReport r = ComputeBusLoad(StageBusTraffic(options));
  EXPECT_EQ(r.cycle_frames, 7);  // The spindle frame is not sent every cycle ...
  // ... but at most twice per 10-cycle refresh window: 200 frames/s of 4 bytes;
  // its read-back (TPDO2) answers every 10th SYNC: 100 frames/s of 4 bytes;
  // the SYNC counter echo: 3 axes every 20th SYNC, 150 frames/s of 1 byte.
  EXPECT_NEAR(r.background_load_worst,
              ((30 + 50 + 150) * 65 + (200 + 100) * CanFrameBits(4).worst) / 1e6, 1e-12);
  EXPECT_LT(r.total_load_worst, 0.8);
  EXPECT_NO_THROW(CheckBusLoad(r, 0.8));
}

TEST(BusLoad, SyncCounterAndItsEchoFitTheBudgetWithTheSpindleAt1kHz) {
  TechnosoftStageOptions options;
  options.spindle.enabled = true;
  options.spindle.node = 1;
  const BusLoadReport r = ComputeBusLoad(StageBusTraffic(options));
  // The SYNC carries its counter: 1 byte, 55..65 bits.
  EXPECT_EQ(r.cycle_bits_nominal, 617 + 8);
  EXPECT_EQ(r.cycle_bits_worst, 745 + 10);
  const double spindle = (200 + 100) * 95 / 1e6;
  const double heartbeats = (30 + 50) * 65 / 1e6;
  const double echo = 150 * 65 / 1e6;
  EXPECT_NEAR(r.total_load_worst, 0.755 + heartbeats + spindle + echo, 1e-12);  // 79.8 %
  EXPECT_LT(r.total_load_worst, 0.8);
  // The echo in every TPDO1 (7-byte TPDO1s, no TPDO3) would not fit: 81.9 %.
  BusTraffic every;
  every.cycle_frames = {{"SYNC", 1, 1}, {"RPDO1", 6, 3}, {"TPDO1 + echo", 7, 3}};
  every.background_frames_per_s = {{"heartbeats", 1, 80}, {"spindle", 4, 300}};
  EXPECT_GT(ComputeBusLoad(every).total_load_worst, 0.8);
  EXPECT_THROW(CheckBusLoad(ComputeBusLoad(every), 0.8), atc::Error);
  // Nor an echo every 10th SYNC (80.8 %); 18 is the shortest period in budget (17: 80.02 %).
  options.sync_echo_cycles = 10;
  EXPECT_GT(ComputeBusLoad(StageBusTraffic(options)).total_load_worst, 0.8);
  options.sync_echo_cycles = 17;
  EXPECT_GT(ComputeBusLoad(StageBusTraffic(options)).total_load_worst, 0.8);
  options.sync_echo_cycles = 18;
  EXPECT_LT(ComputeBusLoad(StageBusTraffic(options)).total_load_worst, 0.8);
}

TEST(BusLoad, RefusesAConfigurationAboveTheLimit) {
  TechnosoftStageOptions options = PlainCycle();
  options.sync_period_s = 0.0005;  // 2 kHz: 149 % worst case.
  const BusLoadReport r = ComputeBusLoad(StageBusTraffic(options));
  EXPECT_NEAR(r.cycle_load_worst, 1.49, 1e-9);
  try {
    CheckBusLoad(r, 0.8);
    FAIL() << "expected a throw";
  } catch (const atc::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bus load 149.5 % (worst case: 7 frames, 745 bits per 0.500 ms cycle"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("exceeds the limit of 80.0 %"), std::string::npos) << what;
  }
  // 8-byte PDOs at 1 kHz: 55 + 6 * 135 = 865 bits, 86.5 %: refused at 80 %, accepted at 90 %.
  BusTraffic t;
  t.cycle_frames = {{"SYNC", 0, 1}, {"RPDO", 8, 3}, {"TPDO", 8, 3}};
  const BusLoadReport big = ComputeBusLoad(t);
  EXPECT_EQ(big.cycle_bits_worst, 865);
  EXPECT_THROW(CheckBusLoad(big, 0.8), atc::Error);
  EXPECT_NO_THROW(CheckBusLoad(big, 0.9));
  // 500 Hz SYNC halves the load.
  options.sync_period_s = 0.002;
  EXPECT_NEAR(ComputeBusLoad(StageBusTraffic(options)).cycle_load_worst, 0.3725, 1e-9);
}

TEST(BusLoad, InvalidTraffic) {
  BusTraffic t;
  t.cycle_frames = {{"too long", 9, 1}};
  EXPECT_THROW(ComputeBusLoad(t), atc::Error);
  t.cycle_frames.clear();
  t.cycle_period_s = 0.0;
  EXPECT_THROW(ComputeBusLoad(t), atc::Error);
  t.cycle_period_s = 0.001;
  t.bitrate_bps = 2e6;
  EXPECT_THROW(ComputeBusLoad(t), atc::Error);
  EXPECT_THROW(CheckBusLoad(BusLoadReport{}, 0.0), atc::Error);
}

}  // namespace
}  // namespace atc::hw
