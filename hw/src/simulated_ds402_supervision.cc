#include "simulated_ds402_supervision.h"

#include "atc/hw/canopen_codec.h"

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

}  // namespace atc::hw::sim
