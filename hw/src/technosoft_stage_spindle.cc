// TechnosoftStage: the spindle enable output (RPDO2 of one drive) and its
// cyclic read-back (TPDO2 of the same drive), see hw/README.md "Spindle wiring".
#include "atc/common/error.h"
#include "atc/hw/technosoft_stage.h"

#include "technosoft_stage_internal.h"

namespace atc::hw {

PdoConfig SpindleOutputPdo() {
  // RPDO2 = digital outputs, acting on receipt (no wait for the SYNC).
  return PdoConfig{true, 2, true, 0, 255, 0, 0, 0, {{0x60FE, 1, 32}}};
}

PdoConfig SpindleReadbackPdo(const SpindleOutputOptions& spindle) {
  // TPDO2 answering every refresh_cycles-th SYNC: the output object as the
  // drive holds it, or the digital inputs (0x60FD) with the enable line wired
  // back to one of them.
  const PdoMapping object = spindle.readback == SpindleOutputOptions::Readback::kOutputObject
                                ? PdoMapping{0x60FE, 1, 32}
                                : PdoMapping{0x60FD, 0, 32};
  return PdoConfig{false, 2, true, 0,       static_cast<std::uint8_t>(spindle.refresh_cycles),
                   0,     0, 0,    {object}};
}

void TechnosoftStage::ConfigureSpindleOutput(std::uint8_t n) {
  const std::uint32_t mask = 1u << options_.spindle.bit;
  master_.WriteU32(n, 0x60FE, 1, 0);  // Off before the mask enables the pin.
  master_.WriteU32(n, 0x60FE, 2, mask);
  const std::uint32_t out = master_.ReadU32(n, 0x60FE, 1);
  const std::uint32_t back = master_.ReadU32(n, 0x60FE, 2);
  ATC_THROW_UNLESS(out == 0 && back == mask,
                   "node " << int{n} << ": spindle output read-back 0x60FE:01 = " << out
                           << ", 0x60FE:02 = " << back << ", expected 0 and " << mask);
  master_.ConfigurePdo(n, SpindleOutputPdo());
  master_.ConfigurePdo(n, SpindleReadbackPdo(options_.spindle));
}

void TechnosoftStage::SendSpindle(bool on, bool force) noexcept {
  if (!options_.spindle.enabled) {
    spindle_out_ = false;
    return;
  }
  ++spindle_age_;
  const bool due = force || spindle_age_ >= options_.spindle.refresh_cycles;
  // Switching off never waits for the refresh; switching on does (bus load).
  if (!due && !(spindle_out_ && !on)) return;
  if (master_.bus_off() || transport_->sending_closed()) {
    spindle_out_ = false;  // The drive drops it on the heartbeat loss that follows.
    return;
  }
  std::uint8_t d[4];
  canopen::PutU32(d, on ? (1u << options_.spindle.bit) : 0u);
  const CanIoStatus st = master_.SendPdo(canopen::RpdoCobId(2, options_.spindle.node), d, 4);
  spindle_age_ = 0;
  spindle_out_ = on && st == CanIoStatus::kOk;
}

void TechnosoftStage::CheckSpindleReadback(double now) noexcept {
  if (!options_.spindle.enabled) {
    spindle_actual_ = false;
    return;
  }
  const NodeMonitor::Tpdo& t = master_.node(options_.spindle.node).tpdo[1];
  if (t.count != readback_seen_ && t.dlc >= 4) {
    readback_seen_ = t.count;
    ++readbacks_;
    readback_at_s_ = now;
    spindle_actual_ = ((canopen::GetU32(t.data.data()) >> options_.spindle.readback_bit) & 1u) != 0;
  }
  // Supervised while the stage runs its cycle; Activate() restarts the clock.
  if (!active_) {
    mismatch_since_s_ = -1.0;
    return;
  }
  const double timeout = options_.spindle.mismatch_timeout_s;
  if (now - readback_at_s_ > timeout) {
    Latch(pipeline::kFaultSpindle, "no read-back of the spindle output");
    return;
  }
  // The read-back samples at a SYNC: after a change it may show the old
  // state for up to refresh_cycles + 1 periods, which the timeout covers.
  if (spindle_actual_ == spindle_out_) {
    mismatch_since_s_ = -1.0;
    return;
  }
  if (mismatch_since_s_ < 0.0) mismatch_since_s_ = now;
  if (now - mismatch_since_s_ > timeout) {
    Latch(pipeline::kFaultSpindle, "the spindle output does not follow its command");
  }
}

}  // namespace atc::hw
