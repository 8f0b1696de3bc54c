#pragma once
/// @file
/// The simulated DS402 drive's implementation class (private to atc_hw),
/// shared by its three files: simulated_ds402_node.cc (object dictionary,
/// lifecycle, frame handling and the public class), simulated_ds402_sdo.cc
/// (SDO server) and simulated_ds402_cia402.cc (CiA 402 state machine, SYNC,
/// supervision).

#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "atc/hw/canopen_codec.h"
#include "atc/hw/ds402.h"
#include "atc/hw/motor_dynamics.h"
#include "atc/hw/simulated_ds402_node.h"

#include "simulated_ds402_od.h"
#include "simulated_ds402_supervision.h"

namespace atc::hw {

class SimulatedDs402Node::Impl {
 public:
  using NmtCommand = canopen::NmtCommand;
  using NmtState = canopen::NmtState;
  using S = Ds402State;
  using OdEntry = sim::OdEntry;
  using OdType = sim::OdType;

  double Now() const;

  Impl(std::unique_ptr<CanTransport> transport, const SimulatedDs402NodeOptions& o)
      : o_(o), transport_(std::move(transport)), motor_(o.dynamics, o.initial_position_counts) {
    ResetApplication();
  }

  ~Impl() { Stop(); }

  void Start() {
    std::lock_guard<std::mutex> lock(mu_);
    if (thread_.joinable()) return;
    stop_ = false;
    PowerOnLocked(Now());
    thread_ = std::thread([this] { Run(); });
  }

  void Stop() noexcept {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }

  // Requests from other threads.
  void InjectFault(std::uint16_t code, bool persistent) {
    std::lock_guard<std::mutex> lock(mu_);
    pending_fault_ = true;
    pending_fault_code_ = code;
    pending_fault_persistent_ = persistent;
  }
  void ClearFaultCondition() {
    std::lock_guard<std::mutex> lock(mu_);
    persistent_fault_ = false;
  }
  void SetMuted(bool muted) {
    std::lock_guard<std::mutex> lock(mu_);
    muted_ = muted;
  }
  void StickOutputs(bool stuck) {
    std::lock_guard<std::mutex> lock(mu_);
    outputs_stuck_ = stuck;
  }
  void SetFeedbackLag(int syncs) {
    std::lock_guard<std::mutex> lock(mu_);
    feedback_lag_ = syncs;
    if (syncs == 0) lagged_.clear();
  }
  void PowerCycle() {
    std::lock_guard<std::mutex> lock(mu_);
    pending_power_cycle_ = true;
  }

  SimulatedNodeSnapshot Snapshot() const {
    std::lock_guard<std::mutex> lock(mu_);
    SimulatedNodeSnapshot s = snap_;
    s.nmt_state = nmt_;
    s.state = state_;
    s.statusword = Statusword();
    s.controlword = static_cast<std::uint16_t>(Get(0x6040, 0));
    s.mode = static_cast<std::int8_t>(Get(0x6061, 0));
    s.position_counts = static_cast<std::int32_t>(std::lround(motor_.position()));
    s.velocity_counts_per_s = motor_.velocity();
    s.target_counts = static_cast<std::int32_t>(Get(0x607A, 0));
    s.heartbeat_ms = static_cast<std::uint16_t>(Get(0x1017, 0));
    s.interpolation_period_value = static_cast<std::uint8_t>(Get(0x60C2, 1));
    s.interpolation_period_index = static_cast<std::int8_t>(Get(0x60C2, 2));
    s.muted = muted_;
    s.clock_s = timers_s_;
    s.digital_outputs = sim::EffectiveOutputs(static_cast<std::uint32_t>(Get(0x60FE, 1)),
                                              static_cast<std::uint32_t>(Get(0x60FE, 2)));
    s.digital_inputs = static_cast<std::uint32_t>(Get(0x60FD, 0));
    s.consumer_entry = static_cast<std::uint32_t>(Get(0x1016, 1));
    s.master_supervised = consumer_.running() && !consumer_.lost();
    s.master_heartbeat_s = consumer_.last_heartbeat_s();
    s.master_losses = consumer_.losses();
    s.master_lost_s = consumer_.lost_at_s();
    return s;
  }

 private:
  // ---------------- object dictionary ----------------
  void Add(std::uint16_t index, std::uint8_t sub, OdType type, bool writable, std::int64_t value,
           bool mappable = false);
  void AddString(std::uint16_t index, const std::string& text);
  std::int64_t Get(std::uint16_t index, std::uint8_t sub) const;
  void Set(std::uint16_t index, std::uint8_t sub, std::int64_t v);
  bool HasIndex(std::uint16_t index) const;
  void ResetCommunicationObjects();
  void ResetApplication();

  // ---------------- lifecycle ----------------
  void PowerOnLocked(double now);
  void FinishBootLocked(double now);
  void Run();
  void ProcessRequestsLocked(double now);
  void TimersLocked(double now);
  void Send(const CanFrame& f);

  // ---------------- frame handling ----------------
  void Handle(const CanFrame& f, double now);
  void HandleNmt(NmtCommand cmd, double now);
  int MappedBytes(std::uint16_t map_index) const;
  void HandleRpdo(int n, const CanFrame& f);
  void ApplyRpdo(int n);
  void SendTpdo(int n);
  CanFrame BuildTpdo(int n) const;
  /// Sends the synchronous TPDOs of this SYNC, through the lag queue.
  void SendSyncTpdos();

  // ---------------- SDO server ----------------
  void HandleSdo(const canopen::SdoRequest& r);
  void Abort(const canopen::SdoRequest& r, std::uint32_t code);
  bool PdoEnabled(bool rpdo, int n) const;

  /// Validates a mapping word for a PDO direction; 0 or an abort code.
  std::uint32_t CheckMapWord(bool rpdo, std::uint32_t w) const;
  std::uint32_t Download(const canopen::SdoRequest& r);

  /// Stores a value with the side effects of the object.
  void WriteObject(std::uint16_t index, std::uint8_t sub, std::int64_t v);

  // ---------------- CiA 402 ----------------
  std::uint16_t Statusword() const;
  void UpdateFeedbackObjects();
  void EnterState(S next);
  bool QuickStopStays() const;
  void ApplyControlword(std::uint16_t cwv);
  void RaiseFault(std::uint16_t code, bool persistent);
  double InterpolationPeriod() const;
  void OnSync(double now, std::uint8_t counter);
  double QuickStopDeceleration() const { return static_cast<double>(Get(0x6085, 0)); }

  /// Consumer heartbeat and the quick stop that runs without SYNC.
  void SuperviseLocked(double now);

  /// The master's heartbeat stopped: EMCY, the 0x6007 action, outputs off.
  void OnMasterLost();
  /// Outputs off (heartbeat loss, fault, quick stop), unless they are stuck.
  void DropOutputs();

  struct TpdoRuntime {
    std::int64_t sync_counter{0};
    double next_due{0.0};
  };
  struct RpdoRuntime {
    bool pending{false};
    std::array<std::uint8_t, 8> data{};
  };
  struct Segmented {
    bool active{false};
    std::string data;
    std::size_t offset{0};
    bool toggle{false};
    std::uint16_t index{0};
    std::uint8_t sub{0};
  };

  SimulatedDs402NodeOptions o_;
  std::unique_ptr<CanTransport> transport_;
  mutable std::mutex mu_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::map<std::uint32_t, OdEntry> od_;
  std::array<TpdoRuntime, canopen::kMaxPdos> tpdo_{};
  std::array<RpdoRuntime, canopen::kMaxPdos> rpdo_{};
  Segmented segmented_;
  MotorDynamics motor_;
  NmtState nmt_{NmtState::kBootUp};
  S state_{S::kNotReadyToSwitchOn};
  std::uint16_t prev_controlword_{0};
  bool persistent_fault_{false};
  bool awaiting_first_target_{false};
  bool booting_{false};
  double boot_due_{0.0};
  double next_heartbeat_{0.0};
  double next_tmlcan_{0.0};
  std::uint32_t tmlcan_counter_{0};
  bool muted_{false};
  bool outputs_stuck_{false};
  int feedback_lag_{0};
  std::uint64_t sync_number_{0};  ///< SYNCs handled (the lag queue's clock).
  std::deque<std::pair<std::uint64_t, CanFrame>> lagged_;
  bool pending_fault_{false};
  std::uint16_t pending_fault_code_{0};
  bool pending_fault_persistent_{false};
  bool pending_power_cycle_{false};
  SimulatedNodeSnapshot snap_{};
  sim::HeartbeatConsumer consumer_;
  double now_{0.0};
  double timers_s_{0.0};
  double last_sync_s_{0.0};
  double last_free_brake_s_{0.0};
};

}  // namespace atc::hw
