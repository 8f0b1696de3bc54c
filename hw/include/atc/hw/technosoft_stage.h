#pragma once
/// @file
/// The xyz table-top prototype (paper §2.7) as a pipeline::MotorBus: three
/// Technosoft intelligent motors with CANopen firmware (CiA 402, cyclic
/// synchronous position) behind one CanopenMaster.
///
/// Cycle (one SYNC per Write, sent at the start of the next Read, so at a
/// fixed phase of the loop's tick whatever the tick computes):
///   Read:  the SYNC (stamped with the Read's t_s), at which the drives apply
///          the targets of the previous Write and sample their feedback;
///          then drain the bus: TPDO1 of each axis = statusword + position
///          actual (0x6041, 0x6064), normally the answer to the previous SYNC
///          and stamped with its time; heartbeats, EMCYs and error frames
///          update the faults.
///   Write: per axis RPDO1 = controlword + target (0x6040, 0x607A), the target
///          stepped from the previous target by at most max_speed * period,
///          applied at the next SYNC (one period later); the spindle output
///          (RPDO2) acts on receipt, in this tick.
/// Feedback attribution: each TPDO1 is stamped with the SYNC it answers, not
/// the one before its arrival. TPDO1 number n of an axis answers SYNC n +
/// offset (one TPDO1 per SYNC), bounded by its arrival: a frame received
/// after SYNC s went out answers s - max_feedback_lag_syncs .. s. Every
/// sync_echo_cycles SYNCs the drive's TPDO3 echoes the SYNC counter of its
/// sample: it re-anchors the offset (lost frames) and measures the lag; a lag
/// above max_feedback_lag_syncs (a drive answering every SYNC but k SYNCs
/// late, which counting cannot see) or no echo for 2 x sync_echo_cycles
/// SYNCs latches kFaultCommunication. Read is fresh (kOk) only when the
/// feedback answers the previous SYNC or the current one.
/// While an axis is not in Operation Enabled (enabling, stopping, faulted)
/// its target is its actual position, so the first setpoint a drive follows
/// equals its actual position and no request can make it jump.
///
/// Faults: any latched fault (EMCY, heartbeat loss, bus-off, error passive, a
/// drive leaving Operation Enabled or NMT operational, a node that rebooted,
/// missing TPDOs) powers the spindle off and quick-stops every axis; Read/Write
/// then return kError. Activate() and Deactivate() end within deadlines on the
/// clock (see hw/README.md) whatever the drives answer. Recovery:
///  - drive faults (EMCY): ResetFaults() clears the latched bits and starts
///    the rising-edge fault reset and the re-enable (target seeded to the
///    actual position); call it every cycle until it returns true, i.e. until
///    every drive is back in Operation Enabled. A reset that does not complete
///    within state_timeout_s latches kFaultDriveState;
///  - bus-off: sending stays closed and nothing is sent, the transport's TX
///    queue was dropped; only Activate() (or Deactivate()) restarts the
///    controller, and the first frames after the restart are the stop commands;
///  - communication faults (EMCY 0x7500/0x81xx, TPDOs missing for
///    max_missed_feedback SYNCs, a heartbeat reporting a drive out of NMT
///    operational, the controller entering error passive, a SYNC counter echo
///    showing old feedback or none): Activate();
///  - heartbeat loss or a rebooted node: Deactivate(), Configure(), Activate().
///
/// Supervision of the master by the drives: the master produces a heartbeat
/// (0x700 + master_node_id, every master_heartbeat_period_s, from every Poll);
/// Configure() gives every drive a consumer heartbeat on it (0x1016, time
/// drive_heartbeat_timeout_s) and the stop behaviour (0x6007 abort connection,
/// 0x605A quick stop, 0x605B shutdown, 0x605C disable operation, 0x605E fault
/// reaction, 0x6085 quick-stop deceleration), each written and read back. A
/// master that hangs, dies or loses the bus is stopped by the drives.
///
/// Spindle: the prototype's milling device (Stryker) has its own console and no
/// CAN interface. With `spindle` configured, one bit of a drive's digital
/// outputs (0x60FE:01, enabled by the 0x60FE:02 mask) is wired to the
/// console's enable input (see hw/README.md): RPDO2 of that drive carries
/// 0x60FE:01, acting on receipt (transmission type 255). It is sent in the
/// cycle the command changes and refreshed every spindle.refresh_cycles; a
/// fault, Deactivate() or a refused setpoint clears it in the same cycle, and
/// the drive clears it by itself on heartbeat loss, fault and quick stop.
/// spindle_rpm() keeps the commanded speed; spindle_output() what was sent.
/// The actual state is read back cyclically (TPDO2 of that drive, every
/// refresh_cycles-th SYNC: 0x60FE:01 or a digital input 0x60FD wired to the
/// enable line); a read-back that does not follow the output as sent, or
/// none, for longer than spindle.mismatch_timeout_s latches kFaultSpindle.
/// JointState::spindle_on is the read-back.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>

#include <Eigen/Core>

#include "atc/hw/axis_units.h"
#include "atc/hw/bus_load.h"
#include "atc/hw/can_transport.h"
#include "atc/hw/canopen_master.h"
#include "atc/hw/ds402.h"
#include "atc/pipeline/hardware.h"

namespace atc::hw {

/// The spindle enable: one bit of a drive's digital outputs (0x60FE).
struct SpindleOutputOptions {
  /// Where the actual state of the output is read back from (TPDO2 of the
  /// spindle node, answering every refresh_cycles-th SYNC).
  enum class Readback : std::uint8_t {
    kOutputObject,  ///< 0x60FE:01 as the drive reports it (drive not acting, dropped output).
    kDigitalInput,  ///< 0x60FD, an input wired to the enable line (also relay and wire faults).
  };
  bool enabled{false};     ///< false: no output (the command is only kept as a value).
  std::uint8_t node{0};    ///< Node id of the drive whose output is wired; one of node_ids.
  int bit{16};             ///< Bit of 0x60FE:01 (16..31 are the manufacturer's outputs).
  int refresh_cycles{10};  ///< Re-sent (and read back) every this many cycles (bus load).
  Readback readback{Readback::kOutputObject};
  int readback_bit{16};  ///< Bit of the read-back object; equals `bit` for kOutputObject.
  /// A read-back that differs from the output as sent for longer than this, or
  /// none for this long, is a latched kFaultSpindle. At least twice the
  /// read-back period (refresh_cycles + 1 SYNC periods).
  double mismatch_timeout_s{0.05};
};

/// Options of TechnosoftStage.
struct TechnosoftStageOptions {
  std::array<std::uint8_t, 3> node_ids{1, 2, 3};  ///< CANopen node id of axis x, y, z.
  std::array<AxisScaling, 3> scaling{};
  /// Software limits of the joints; the prototype restricts motion to a
  /// 25 mm cube (paper §2.7). The drives get limits (0x607D) drive_limit_margin_mm wider.
  Eigen::Vector3d joint_min_mm{-12.5, -12.5, -12.5};
  Eigen::Vector3d joint_max_mm{12.5, 12.5, 12.5};
  double drive_limit_margin_mm{1.0};
  double sync_period_s{0.001};                      ///< SYNC and interpolation period (0x60C2).
  double max_speed_mm_per_s{kStageMaxSpeedMmPerS};  ///< Setpoint step limit per period.
  double heartbeat_period_s{0.1};                   ///< Producer time written to 0x1017.
  double heartbeat_timeout_s{0.35};                 ///< Consumer: lost after this long without one.
  double state_timeout_s{2.0};                      ///< DS402 transitions (yarp driveStateTimeout).
  double boot_timeout_s{2.0};                       ///< Boot-up after NMT reset node.
  double feedback_timeout_s{0.02};  ///< Per cycle of Activate/Deactivate, waiting for TPDOs.
  /// Supervision of the master by the drives (see the file comment).
  std::uint8_t master_node_id{127};          ///< The master's own node id (its heartbeat id).
  double master_heartbeat_period_s{0.02};    ///< Producer period of the master.
  double drive_heartbeat_timeout_s{0.1};     ///< Consumer time 0x1016 of every drive.
  std::int16_t abort_connection_option{3};   ///< 0x6007: 3 = quick stop.
  std::int16_t quick_stop_option{2};         ///< 0x605A: 2 = quick-stop ramp, then disabled.
  std::int16_t shutdown_option{0};           ///< 0x605B: 0 = disable the power stage.
  std::int16_t disable_operation_option{1};  ///< 0x605C: 1 = slow down, then disable.
  std::int16_t fault_reaction_option{2};     ///< 0x605E: 2 = quick-stop ramp.
  double quick_stop_decel_mm_per_s2{2.0e4};  ///< 0x6085, converted to counts/s^2 per axis.
  SpindleOutputOptions spindle{};
  int max_missed_feedback{10};  ///< Consecutive SYNCs without TPDO before a fault.
  /// Feedback freshness against the SYNC (see "Feedback attribution" above).
  /// The SYNC carries the CiA 301 counter 1..sync_counter_overflow (0x1019 of
  /// the master, the SYNC producer; 0: SYNC without counter, no echo possible).
  int sync_counter_overflow{240};
  /// Every this many SYNCs each drive's TPDO3 echoes the counter of the SYNC
  /// its feedback sample belongs to (sync_echo_index, 1 byte); 0: no echo.
  int sync_echo_cycles{20};
  /// The drive object holding the counter of the SYNC of its last feedback
  /// sample (manufacturer-specific, UNSIGNED8; see hw/README.md).
  std::uint16_t sync_echo_index{0x2F00};
  /// Feedback received up to this many SYNCs after the one it answers is on
  /// time (1: the answer to a SYNC may arrive after the next SYNC went out);
  /// an echo showing more latches kFaultCommunication.
  int max_feedback_lag_syncs{1};
  bool reset_nodes{true};  ///< NMT reset node during Configure().
  double bitrate_bps{1.0e6};
  double bus_load_limit{0.8};  ///< Worst-case load refused above this.
  CanopenMasterOptions master{};
  /// @throws atc::Error naming the field, value and rule.
  void Validate() const;
  void ValidateSupervision() const;  ///< The master supervision, stop and spindle fields.
};

/// The cyclic traffic of a stage configuration (for the budget and `atc doctor`).
BusTraffic StageBusTraffic(const TechnosoftStageOptions& options);

/// The stage. Not thread-safe: one loop thread calls everything.
class TechnosoftStage final : public pipeline::MotorBus {
 public:
  /// @throws atc::Error when `transport` is null or the options are invalid.
  TechnosoftStage(std::unique_ptr<CanTransport> transport, const TechnosoftStageOptions& options);
  ~TechnosoftStage() override;

  std::string Describe() const override;
  /// Checks the bus-load budget, identifies every node (refusing TMLCAN),
  /// resets them, writes heartbeat, mode 8, interpolation period, software
  /// limits and the PDOs (with read-back), then starts them (NMT).
  /// @throws atc::Error naming the node and object.
  void Configure() override;
  /// Explicit (re-)enable: restarts the transport after a bus-off, resets
  /// drive faults and brings every drive to Operation Enabled holding its
  /// actual position. @throws atc::Error on timeout, naming node and state.
  void Activate() override;
  /// Drops queued frames (E-stop), quick-stops, then disables every drive
  /// and puts the nodes in pre-operational.
  void Deactivate() noexcept override;
  pipeline::HwStatus Read(double t_s, pipeline::JointState* state) noexcept override;
  pipeline::HwStatus Write(double t_s, const Eigen::Vector3d& joint_setpoint,
                           double spindle_rpm) noexcept override;
  bool ResetFaults() noexcept override;

  /// Spindle command kept as a value (see the file comment), rpm.
  double spindle_rpm() const noexcept { return spindle_rpm_; }
  /// The spindle enable as last sent to the output (false without `spindle`,
  /// while sending is closed, and from the cycle of any fault).
  bool spindle_output() const noexcept { return spindle_out_; }
  /// The output as last read back from the drive (JointState::spindle_on).
  bool spindle_readback() const noexcept { return spindle_actual_; }
  /// Read-back frames received since Configure().
  std::uint64_t spindle_readbacks() const noexcept { return readbacks_; }
  const BusLoadReport& bus_load() const noexcept { return bus_load_; }
  const std::array<NodeIdentity, 3>& identities() const noexcept { return identities_; }
  Ds402State axis_state(int axis) const noexcept;
  /// Targets of the last RPDOs, mm.
  Eigen::Vector3d commanded_mm() const noexcept { return commanded_mm_; }
  std::uint32_t latched_faults() const noexcept { return faults_; }
  /// A short static reason for the latest latched fault ("" when none).
  const char* fault_reason() const noexcept override { return fault_reason_; }
  std::uint64_t sync_count() const noexcept { return sync_count_; }
  /// Number of the SYNC (1 = the first since construction) the last feedback
  /// of `axis` answers; 0 before any.
  std::int64_t answered_sync(int axis) const noexcept;
  /// The lag in SYNCs of `axis`'s last SYNC counter echo; -1 before any.
  int feedback_lag(int axis) const noexcept;
  /// SYNC counter echoes taken from `axis` since construction.
  std::uint64_t sync_echoes(int axis) const noexcept;
  bool configured() const noexcept { return configured_; }
  bool active() const noexcept { return active_; }
  /// Transitions into error passive that flushed the TX queue.
  std::uint64_t error_passive_flushes() const noexcept { return error_passive_flushes_; }
  CanopenMaster& master() noexcept { return master_; }

 private:
  static constexpr int kSyncTimes = 256;  ///< SYNCs remembered (stamps, arrival counts).
  struct Axis {
    std::uint8_t node{0};
    Ds402Axis drive;
    std::uint16_t controlword{0};
    std::uint16_t statusword{0};
    std::int32_t actual_counts{0};
    double actual_mm{0.0};
    double velocity_mm_per_s{0.0};
    double sample_stamp_s{0.0};
    bool have_feedback{false};
    std::uint64_t tpdo_count_at_sync{0};  ///< TPDOs received before the last SYNC.
    std::uint64_t tpdo_count_seen{0};
    /// TPDO1 number n answers SYNC number n + sync_offset (when offset_known).
    bool offset_known{false};
    std::int64_t sync_offset{0};
    std::int64_t answered_sync{0};  ///< The SYNC the last feedback answers.
    /// TPDO1s received before SYNC n went out, at n % kSyncTimes.
    std::array<std::uint64_t, kSyncTimes> tpdo1_at_sync{};
    std::uint64_t echo_count_seen{0};
    std::uint64_t echoes{0};       ///< Valid echoes taken.
    int echo_missed{0};            ///< SYNCs since the last valid echo.
    int feedback_lag{-1};          ///< Lag of the last echo, SYNCs.
    std::uint64_t reset_count{0};  ///< TPDOs received before SYNC number reset_sync_.
    int missed{0};
    bool was_enabled{false};
    std::uint64_t boot_ups_at_configure{0};
    std::uint64_t heartbeats_at_active{0};
    std::uint16_t last_emcy{0};
    static constexpr int kHistory = 10;                         ///< Velocity window, samples.
    std::array<std::pair<double, double>, kHistory> history{};  ///< (mm, stamp) ring.
    int history_head{0};
    int history_size{0};
  };

  void Latch(std::uint32_t bits, const char* reason) noexcept;
  /// Poll and per-axis feedback; returns true when every axis is fresh.
  bool ProcessFeedback(double now) noexcept;
  /// Sends RPDOs (hold: target = actual) and the spindle output; the SYNC
  /// that applies the targets is then due.
  void SendSetpoints(const Eigen::Vector3d* goal_mm) noexcept;
  /// Feeds the statusword to the axis' state machine; latches a drive leaving
  /// Operation Enabled or a transition that times out.
  void UpdateDriveState(Axis& a, double now) noexcept;
  /// Sends the SYNC stamped `t_s` and counts, per axis, the SYNCs without a TPDO.
  void SendSync(double t_s) noexcept;
  /// Takes a SYNC counter echo of `a`: measures its lag, re-anchors the
  /// attribution of its TPDO1s and latches a lag above max_feedback_lag_syncs.
  void TakeSyncEcho(Axis& a, const NodeMonitor::Tpdo& echo) noexcept;
  /// The SYNC the newest TPDO1 of `a` answers (see "Feedback attribution").
  std::int64_t AttributeFeedback(Axis& a, const NodeMonitor::Tpdo& t) noexcept;
  double SyncTime(std::int64_t sync) const noexcept;
  /// The last SYNC sent before TPDO1 number `tpdo1` of `a` arrived (0: unknown).
  std::int64_t SyncBeforeArrival(const Axis& a, std::uint64_t tpdo1) const noexcept;
  /// A blocking cycle of Activate/Deactivate at the SYNC period.
  void HoldCycle(double* next_tick) noexcept;
  void StopAllAxes(double now) noexcept;
  /// Sends the spindle output when it changes or is due for a refresh.
  void SendSpindle(bool on, bool force) noexcept;
  /// Writes and reads back the supervision and stop objects of one axis.
  void ConfigureSupervision(int axis);
  void ConfigureSpindleOutput(std::uint8_t node);
  void ConfigureSyncEcho(std::uint8_t node);
  /// Takes the read-back TPDO2 and latches kFaultSpindle when it does not
  /// follow the output as sent for longer than mismatch_timeout_s.
  void CheckSpindleReadback(double now) noexcept;
  /// Restarts the transport after a bus-off and sends the stop commands first
  /// (spindle off, quick stop or disable voltage, SYNC). False: no restart.
  bool RecoverBus() noexcept;
  /// Always throws (atc::Error naming the late axes), after quick-stopping.
  void ThrowActivateDeadline(const std::array<std::uint64_t, 3>& seen_at_request);
  std::string AxisReport(const Axis& a) const;

  std::unique_ptr<CanTransport> transport_;
  TechnosoftStageOptions options_;
  CanopenMaster master_;
  BusLoadReport bus_load_{};
  std::array<NodeIdentity, 3> identities_{};
  std::array<Axis, 3> axes_{};
  Eigen::Vector3d commanded_mm_{Eigen::Vector3d::Zero()};
  double max_step_mm_{0.0};
  double spindle_rpm_{0.0};
  bool spindle_out_{false};
  int spindle_age_{0};              ///< Cycles since the spindle output was last sent.
  bool spindle_actual_{false};      ///< The read-back state.
  std::uint64_t readbacks_{0};      ///< Read-back TPDOs taken.
  std::uint64_t readback_seen_{0};  ///< Count of the TPDO2 last taken.
  double readback_at_s_{0.0};       ///< Master clock of the last read-back (or of Activate).
  double mismatch_since_s_{-1.0};   ///< Start of the current mismatch; < 0: none.
  std::uint32_t faults_{pipeline::kFaultNone};
  const char* fault_reason_{""};
  bool configured_{false};
  bool active_{false};
  bool needs_configure_{false};
  bool stopping_{false};
  bool error_passive_{false};
  std::uint64_t error_passive_flushes_{0};
  std::uint64_t sync_count_{0};
  std::uint64_t reset_sync_{0};  ///< First SYNC applying the last fault reset's controlwords.
  bool sync_due_{false};         ///< Targets were sent: the next Read starts with the SYNC.
  std::array<double, kSyncTimes> sync_times_{};
  /// Echoes of samples from SYNCs before this one are not judged (set when
  /// the stage becomes healthy: end of Activate, a fault reset).
  std::int64_t lag_check_from_sync_{0};  ///< Stamp of SYNC n at n % kSyncTimes.
  double internal_t_s_{0.0};             ///< Loop time used by Activate/Deactivate cycles.
};

}  // namespace atc::hw
