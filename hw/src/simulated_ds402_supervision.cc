#include "simulated_ds402_supervision.h"

#include "atc/hw/canopen_codec.h"

#include "simulated_ds402_od.h"

namespace atc::hw::sim {

void HeartbeatConsumer::Configure(std::uint32_t entry) noexcept {
  producer_ = static_cast<std::uint8_t>((entry >> 16) & 0x7F);
  time_s_ = 1e-3 * static_cast<double>(entry & 0xFFFF);
  running_ = false;
  lost_ = false;
}

bool HeartbeatConsumer::OnFrame(const CanFrame& frame, double now_s) noexcept {
  std::uint8_t node = 0;
  canopen::NmtState state{};
  if (!canopen::DecodeHeartbeat(frame, &node, &state)) return false;
  if (!enabled() || node != producer_) return false;
  running_ = true;
  lost_ = false;
  last_s_ = now_s;
  return true;
}

bool HeartbeatConsumer::Expired(double now_s) noexcept {
  if (!enabled() || !running_ || lost_) return false;
  if (now_s - last_s_ <= time_s_) return false;
  lost_ = true;
  lost_at_s_ = now_s;
  ++losses_;
  return true;
}

AbortConnectionAction DecodeAbortConnectionOption(std::int64_t option) noexcept {
  switch (option) {
    case 0:
      return AbortConnectionAction::kNone;
    case 2:
      return AbortConnectionAction::kDisableVoltage;
    case 3:
      return AbortConnectionAction::kQuickStop;
    default:
      return AbortConnectionAction::kFault;
  }
}

std::uint32_t ValueRangeAbort(std::uint16_t idx, std::uint8_t sub, std::int64_t v) noexcept {
  if (idx == 0x6060 && !(v == 1 || v == 3 || v == 6 || v == 7 || v == 8 || v == 9 || v == 10)) {
    return canopen::kSdoAbortInvalidValue;
  }
  if (idx == 0x60C2 && sub == 1 && v < 1) return canopen::kSdoAbortValueLow;
  if (idx == 0x60C2 && sub == 2 && (v < -6 || v > -1)) return canopen::kSdoAbortInvalidValue;
  if (idx == 0x605A && (v < 0 || v > 8)) return canopen::kSdoAbortInvalidValue;
  if (idx == 0x6007 && !ValidAbortConnectionOption(v)) return canopen::kSdoAbortInvalidValue;
  if ((idx == 0x605B || idx == 0x605C) && !ValidShutdownOption(v)) {
    return canopen::kSdoAbortInvalidValue;
  }
  if (idx == 0x605E && !ValidFaultReactionOption(v)) return canopen::kSdoAbortInvalidValue;
  if (idx == 0x6085 && v < 1) return canopen::kSdoAbortValueLow;
  return 0;
}

}  // namespace atc::hw::sim
