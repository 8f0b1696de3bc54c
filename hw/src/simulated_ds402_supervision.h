#pragma once
/// @file
/// Supervision parts of the simulated DS402 drive (private to atc_hw): the
/// consumer heartbeat of CiA 301 §7.2.8.3.2.3 (object 0x1016), the abort
/// connection option code of CiA 402-2 (0x6007) and the digital outputs
/// (0x60FE). Kept apart from simulated_ds402_node.cc so each file stays small
/// and the rules can be tested without a thread.

#include <cstdint>

#include "atc/hw/can_frame.h"

namespace atc::hw::sim {

/// EMCY code of a heartbeat (or life guard) event, CiA 301 Table 21.
inline constexpr std::uint16_t kEmcyHeartbeatLost = 0x8130;

/// Supervises the heartbeat of one producer (the master).
class HeartbeatConsumer {
 public:
  /// A 0x1016 sub-entry: producer node id in bits 16..22, consumer time in ms
  /// in bits 0..15. Node 0 or time 0 switches the supervision off. Restarts it.
  void Configure(std::uint32_t entry) noexcept;
  /// Takes a frame; true when it is a heartbeat of the supervised producer.
  /// CiA 301: the supervision starts with the first heartbeat received.
  bool OnFrame(const CanFrame& frame, double now_s) noexcept;
  /// True exactly once per loss: when more than the consumer time passed since
  /// the producer's last heartbeat. A later heartbeat re-arms the supervision.
  bool Expired(double now_s) noexcept;

  bool enabled() const noexcept { return producer_ != 0 && time_s_ > 0.0; }
  bool running() const noexcept { return running_; }
  bool lost() const noexcept { return lost_; }
  std::uint8_t producer() const noexcept { return producer_; }
  double time_s() const noexcept { return time_s_; }
  double last_heartbeat_s() const noexcept { return last_s_; }
  double lost_at_s() const noexcept { return lost_at_s_; }
  std::uint64_t losses() const noexcept { return losses_; }

 private:
  std::uint8_t producer_{0};
  double time_s_{0.0};
  bool running_{false};
  bool lost_{false};
  double last_s_{0.0};
  double lost_at_s_{0.0};
  std::uint64_t losses_{0};
};

/// What a drive does when the master's heartbeat is lost (0x6007).
enum class AbortConnectionAction : std::uint8_t {
  kNone = 0,            ///< 0: no action.
  kFault = 1,           ///< 1: fault signal (Fault Reaction Active, then Fault).
  kDisableVoltage = 2,  ///< 2: disable voltage command (power stage off).
  kQuickStop = 3,       ///< 3: quick stop command (brake on 0x6085, then per 0x605A).
};
/// The action of a 0x6007 value; values outside 0..3 act as kFault (the
/// manufacturer-specific range is treated as the safest defined reaction).
AbortConnectionAction DecodeAbortConnectionOption(std::int64_t option) noexcept;

/// True when a 0x6007 value is accepted by the simulated drive (0..3).
inline bool ValidAbortConnectionOption(std::int64_t v) noexcept { return v >= 0 && v <= 3; }
/// 0x605B shutdown / 0x605C disable operation option codes: 0 or 1.
inline bool ValidShutdownOption(std::int64_t v) noexcept { return v == 0 || v == 1; }
/// 0x605E fault reaction option code: 0 (coast), 1 (slow down), 2 (quick stop ramp).
inline bool ValidFaultReactionOption(std::int64_t v) noexcept { return v >= 0 && v <= 2; }

/// Digital outputs (0x60FE): the pins are the physical outputs (sub 1) where
/// the enable mask (sub 2) has a 1.
inline std::uint32_t EffectiveOutputs(std::uint32_t physical, std::uint32_t mask) noexcept {
  return physical & mask;
}

}  // namespace atc::hw::sim
