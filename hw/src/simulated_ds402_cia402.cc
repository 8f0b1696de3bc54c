// The simulated DS402 drive: the CiA 402 state machine, the SYNC step of
// the motor and its feedback objects, and the supervision of the master.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "simulated_ds402_impl.h"
#include "simulated_ds402_supervision.h"

namespace atc::hw {

std::uint16_t SimulatedDs402Node::Impl::Statusword() const {
  std::uint16_t sw = EncodeStatusword(state_, o_.statusword_quick_stop_bit);
  sw |= kStatusRemote;
  if (state_ == S::kOperationEnabled && Get(0x6061, 0) == 8) {
    sw |= kStatusFollowingCommand;
    if (std::abs(static_cast<double>(Get(0x607A, 0)) - motor_.position()) < 1.0) {
      sw |= kStatusTargetReached;
    }
  }
  if (persistent_fault_) sw |= kStatusWarning;
  return sw;
}

void SimulatedDs402Node::Impl::UpdateFeedbackObjects() {
  const auto pos = static_cast<std::int64_t>(std::lround(motor_.position()));
  Set(0x6064, 0, pos);
  Set(0x6063, 0, pos);
  Set(0x606C, 0, static_cast<std::int64_t>(std::lround(motor_.velocity())));
  Set(0x6041, 0, Statusword());
  // The inputs are sampled with the feedback: the wired output pin, if any.
  std::uint32_t inputs = 0;
  if (o_.loopback_output_bit >= 0) {
    const std::uint32_t pins = sim::EffectiveOutputs(static_cast<std::uint32_t>(Get(0x60FE, 1)),
                                                     static_cast<std::uint32_t>(Get(0x60FE, 2)));
    if (((pins >> o_.loopback_output_bit) & 1u) != 0) inputs |= 1u << o_.loopback_input_bit;
  }
  Set(0x60FD, 0, inputs);
}

void SimulatedDs402Node::Impl::DropOutputs() {
  if (!outputs_stuck_) Set(0x60FE, 1, 0);
}

void SimulatedDs402Node::Impl::EnterState(S next) {
  if (next == S::kOperationEnabled && state_ != S::kOperationEnabled) {
    awaiting_first_target_ = true;
    snap_.position_at_enable_counts = static_cast<std::int32_t>(std::lround(motor_.position()));
  }
  if (next != state_) snap_.state_entered_s = now_;
  // Outputs drop with a quick stop or a fault (the spindle enable is wired to one).
  if (next == S::kQuickStopActive || next == S::kFaultReactionActive || next == S::kFault) {
    DropOutputs();
  }
  state_ = next;
  UpdateFeedbackObjects();
}

bool SimulatedDs402Node::Impl::QuickStopStays() const {
  const auto option = Get(0x605A, 0);
  return option >= 5 && option <= 8;
}

void SimulatedDs402Node::Impl::ApplyControlword(std::uint16_t cwv) {
  const bool rising = (cwv & 0x80) != 0 && (prev_controlword_ & 0x80) == 0;
  prev_controlword_ = cwv;
  const Ds402Command cmd = DecodeControlword(cwv);
  switch (state_) {
    case S::kFault:
      if (rising && !persistent_fault_) {
        ++snap_.fault_resets;
        Set(0x1001, 0, 0);
        canopen::EmcyMessage m;  // Error reset.
        m.node = o_.node_id;
        Send(canopen::EncodeEmcy(m));
        EnterState(S::kSwitchOnDisabled);  // Transition 15.
      }
      return;
    case S::kSwitchOnDisabled:
      if (cmd == Ds402Command::kShutdown) EnterState(S::kReadyToSwitchOn);
      return;
    case S::kReadyToSwitchOn:
      if (cmd == Ds402Command::kSwitchOn) EnterState(S::kSwitchedOn);
      if (cmd == Ds402Command::kEnableOperation) EnterState(S::kSwitchedOn);  // 3, then 4.
      if (cmd == Ds402Command::kDisableVoltage || cmd == Ds402Command::kQuickStop) {
        EnterState(S::kSwitchOnDisabled);
      }
      return;
    case S::kSwitchedOn:
      if (cmd == Ds402Command::kEnableOperation) EnterState(S::kOperationEnabled);
      if (cmd == Ds402Command::kShutdown) EnterState(S::kReadyToSwitchOn);
      if (cmd == Ds402Command::kDisableVoltage || cmd == Ds402Command::kQuickStop) {
        EnterState(S::kSwitchOnDisabled);
      }
      return;
    case S::kOperationEnabled:
      if (cmd == Ds402Command::kSwitchOn) EnterState(S::kSwitchedOn);
      if (cmd == Ds402Command::kShutdown) EnterState(S::kReadyToSwitchOn);
      if (cmd == Ds402Command::kDisableVoltage) EnterState(S::kSwitchOnDisabled);
      if (cmd == Ds402Command::kQuickStop) EnterState(S::kQuickStopActive);
      return;
    case S::kQuickStopActive:
      if (cmd == Ds402Command::kDisableVoltage) EnterState(S::kSwitchOnDisabled);
      if (cmd == Ds402Command::kEnableOperation && QuickStopStays()) {
        EnterState(S::kOperationEnabled);  // Transition 16.
      }
      return;
    default:
      return;
  }
}

void SimulatedDs402Node::Impl::RaiseFault(std::uint16_t code, bool persistent) {
  persistent_fault_ = persistent_fault_ || persistent;
  std::uint8_t reg = 0x01;
  if ((code & 0xF000) == 0x2000) reg |= 0x02;
  if ((code & 0xF000) == 0x3000) reg |= 0x04;
  if ((code & 0xF000) == 0x4000) reg |= 0x08;
  if ((code & 0xFF00) == 0x8100 || code == 0x7500) reg |= 0x10;
  if ((code & 0xFF00) == 0xFF00) reg |= 0x80;
  Set(0x1001, 0, reg);
  canopen::EmcyMessage m;
  m.node = o_.node_id;
  m.code = code;
  m.error_register = reg;
  Send(canopen::EncodeEmcy(m));
  ++snap_.emcys;
  snap_.last_emcy_code = code;
  if (state_ != S::kFault && state_ != S::kFaultReactionActive) {
    EnterState(S::kFaultReactionActive);  // Transition 13; 14 follows in TimersLocked.
  }
  motor_.Stop();
}

double SimulatedDs402Node::Impl::InterpolationPeriod() const {
  const double value = static_cast<double>(Get(0x60C2, 1));
  const double exponent = static_cast<double>(Get(0x60C2, 2));
  const double p = value * std::pow(10.0, exponent);
  return p > 0.0 ? p : 1e-3;
}

void SimulatedDs402Node::Impl::OnSync(double now, std::uint8_t counter) {
  ++snap_.syncs;
  last_sync_s_ = now;
  Set(o_.sync_echo_index, 0, counter);  // The sample taken below belongs to this SYNC.
  for (int n = 1; n <= canopen::kMaxPdos; ++n) {
    if (rpdo_[static_cast<std::size_t>(n - 1)].pending) ApplyRpdo(n);
  }
  // Level-triggered commands act every cycle (e.g. 0x0F from Ready to Switch On: 3 then 4).
  ApplyControlword(static_cast<std::uint16_t>(Get(0x6040, 0)));
  const double dt = InterpolationPeriod();
  if (state_ == S::kOperationEnabled) {
    if (Get(0x6061, 0) == 8) {
      double target = static_cast<double>(Get(0x607A, 0));
      if (awaiting_first_target_) {
        awaiting_first_target_ = false;
        snap_.has_first_enabled_target = true;
        snap_.first_enabled_target_counts = static_cast<std::int32_t>(target);
      }
      const auto lo = Get(0x607D, 1);
      const auto hi = Get(0x607D, 2);
      if (lo < hi && (target < static_cast<double>(lo) || target > static_cast<double>(hi))) {
        RaiseFault(target > static_cast<double>(hi) ? 0xFF06 : 0xFF07, false);
      } else {
        motor_.Step(target, dt);
        const auto window = static_cast<std::uint32_t>(Get(0x6065, 0));
        if (window != 0xFFFFFFFFu &&
            std::abs(target - motor_.position()) > static_cast<double>(window)) {
          RaiseFault(0x8611, false);
        }
      }
    } else {
      motor_.Brake(dt);
    }
  } else if (state_ == S::kQuickStopActive) {
    motor_.Brake(dt, QuickStopDeceleration());
    if (motor_.velocity() == 0.0 && !QuickStopStays()) EnterState(S::kSwitchOnDisabled);  // 12
  } else {
    motor_.Stop();
  }
  UpdateFeedbackObjects();
  SendSyncTpdos();
}

void SimulatedDs402Node::Impl::SendSyncTpdos() {
  ++sync_number_;
  for (int n = 1; n <= canopen::kMaxPdos; ++n) {
    if (!PdoEnabled(false, n)) continue;
    const auto type = Get(canopen::PdoCommIndex(false, n), 2);
    if (type > 240) continue;
    TpdoRuntime& rt = tpdo_[static_cast<std::size_t>(n - 1)];
    if (++rt.sync_counter >= std::max<std::int64_t>(1, type)) {
      rt.sync_counter = 0;
      // Built now (the sample of this SYNC), sent now or feedback_lag_ SYNCs later.
      lagged_.emplace_back(sync_number_, BuildTpdo(n));
    }
  }
  while (!lagged_.empty() &&
         lagged_.front().first + static_cast<std::uint64_t>(feedback_lag_) <= sync_number_) {
    Send(lagged_.front().second);
    ++snap_.tpdos;
    lagged_.pop_front();
  }
}

void SimulatedDs402Node::Impl::SuperviseLocked(double now) {
  if (consumer_.Expired(now)) OnMasterLost();
  // A quick stop (e.g. after the master vanished) brakes on the node's own
  // clock once the SYNCs stop: a real drive does not need them to stop.
  if (state_ == S::kQuickStopActive && now - last_sync_s_ > 3.0 * InterpolationPeriod()) {
    const double from = std::max(last_sync_s_, last_free_brake_s_);
    motor_.Brake(std::max(0.0, now - from), QuickStopDeceleration());
    last_free_brake_s_ = now;
    if (motor_.velocity() == 0.0 && !QuickStopStays()) EnterState(S::kSwitchOnDisabled);  // 12
    UpdateFeedbackObjects();
  }
}

void SimulatedDs402Node::Impl::OnMasterLost() {
  DropOutputs();
  const sim::AbortConnectionAction action = sim::DecodeAbortConnectionOption(Get(0x6007, 0));
  if (action == sim::AbortConnectionAction::kFault) {
    RaiseFault(sim::kEmcyHeartbeatLost, false);
    return;
  }
  Set(0x1001, 0, 0x11);  // Generic + communication error.
  canopen::EmcyMessage m;
  m.node = o_.node_id;
  m.code = sim::kEmcyHeartbeatLost;
  m.error_register = 0x11;
  Send(canopen::EncodeEmcy(m));
  ++snap_.emcys;
  snap_.last_emcy_code = m.code;
  std::uint16_t command = controlword::kEnableOperation;
  if (action == sim::AbortConnectionAction::kDisableVoltage) command = controlword::kDisableVoltage;
  if (action == sim::AbortConnectionAction::kQuickStop) command = controlword::kQuickStop;
  if (action == sim::AbortConnectionAction::kNone) return;
  // The stored controlword becomes the command too, so that a stale RPDO
  // value re-applied at a later SYNC cannot undo the reaction.
  Set(0x6040, 0, command);
  last_free_brake_s_ = now_;
  ApplyControlword(command);
  if (state_ == S::kSwitchOnDisabled || state_ == S::kSwitchedOn || state_ == S::kReadyToSwitchOn) {
    motor_.Stop();
  }
}

}  // namespace atc::hw
