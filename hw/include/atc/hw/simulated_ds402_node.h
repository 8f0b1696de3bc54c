#pragma once
/// @file
/// A simulated CiA 301/402 motor node that answers like a Technosoft drive
/// with CANopen firmware, running on its own thread over any CanTransport.
/// The fake for tests and a demo target.
///
/// What it implements:
///  - NMT (start, stop, pre-operational, reset node, reset communication),
///    boot-up message, heartbeat producer (0x1017, ms);
///  - SDO server: expedited download, expedited and segmented upload, abort
///    codes for unknown objects/sub-indices, wrong sizes, read-only objects,
///    invalid values and PDO changes the CiA 301 procedure forbids;
///  - four RPDOs and four TPDOs (0x1400.., 0x1600.., 0x1800.., 0x1A00..) with
///    SYNC-cyclic (1..240) and event (254/255 with event timer) transmission;
///    TPDO2 is enabled by default on a 10 ms event timer, as a reminder that
///    a master must disable what it does not use;
///  - the CiA 402 state machine driven by 0x6040 (both quick-stop option
///    variants of 0x605A: 1..4 ends in Switch On Disabled, 5..8 stays in Quick
///    Stop Active), fault reset on the rising edge of bit 7;
///  - cyclic synchronous position (0x6060 = 8): the target 0x607A received
///    before a SYNC is followed for one interpolation period (0x60C2) per
///    SYNC, through MotorDynamics in counts; software limits (0x607D),
///    following-error window (0x6065);
///  - EMCY on injected faults (code, error register 0x1001), and EMCY 0x0000
///    after a fault reset;
///  - supervision of the master: consumer heartbeat 0x1016 (from the first
///    heartbeat received), and on its loss EMCY 0x8130 and the abort connection
///    option 0x6007 (0 none, 1 fault, 2 disable voltage, 3 quick stop); the
///    stop objects 0x605B, 0x605C, 0x605E and the quick-stop deceleration 0x6085
///    (a quick stop brakes on the node's own clock when no SYNC comes);
///  - digital outputs 0x60FE (sub 1 outputs, sub 2 enable mask, mappable in an
///    RPDO or a TPDO); they drop to 0 on heartbeat loss, on a fault and on a
///    quick stop; digital inputs 0x60FD (mappable in a TPDO), with an optional
///    wire from one output pin back to one input (the spindle read-back), and
///    stuck outputs as an injected fault;
///  - the SYNC counter echo: a SYNC's CiA 301 counter byte is kept in the
///    mappable UNSIGNED8 object `sync_echo_index` when the node samples its
///    feedback at that SYNC, so a TPDO mapping it tells which SYNC its data
///    belongs to; and, as an injected fault, synchronous TPDOs that leave k
///    SYNCs late (a drive answering every SYNC with an old sample).
/// Optionally it plays a drive with TMLCAN firmware instead: it ignores every
/// CANopen frame and sends 29-bit frames now and then (synthetic payload).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "atc/hw/can_transport.h"
#include "atc/hw/canopen_codec.h"
#include "atc/hw/ds402.h"
#include "atc/hw/motor_dynamics.h"

namespace atc::hw {

struct AxisScaling;

/// Options of SimulatedDs402Node.
struct SimulatedDs402NodeOptions {
  enum class Protocol : std::uint8_t { kCanopen, kTmlcan };

  std::uint8_t node_id{1};
  Protocol protocol{Protocol::kCanopen};
  std::uint32_t device_type{0x00020192};  ///< CiA 402, servo drive.
  std::uint32_t vendor_id{0x0A7C5117};    ///< Arbitrary: marks the simulation.
  std::uint32_t product_code{0x00000233};
  std::uint32_t revision{0x00010000};
  std::uint32_t serial{1};
  std::string firmware{"F514K"};                              ///< 0x100A; "F2xx" plays TechnoCAN.
  std::string device_name{"ATC simulated Technosoft drive"};  ///< 0x1008.
  /// Motor model in counts and counts per second.
  MotorDynamicsParams dynamics{0.002, 23400.0, 5.4e5};
  std::int32_t initial_position_counts{0};
  std::int16_t quick_stop_option{2};  ///< 0x605A default.
  /// Report bit 5 (quick stop) set in the states where CiA 402 leaves it
  /// unspecified (Switch On Disabled, Fault, ...): drives differ here.
  bool statusword_quick_stop_bit{false};
  std::uint32_t following_error_window_counts{267};  ///< 0x6065 default (10 mm at 26.7 counts/mm).
  double boot_time_s{0.005};           ///< From power-on or reset to the boot-up message.
  double tmlcan_frame_period_s{0.01};  ///< 29-bit chatter of the TMLCAN variant.
  /// An object the node acknowledges on download but does not store (0: none),
  /// playing a firmware that ignores it: a master must read back what it wrote.
  std::uint16_t ack_without_storing{0};
  /// A wire from output pin `loopback_output_bit` (0x60FE) to input
  /// `loopback_input_bit` (0x60FD); -1 for both: no wire.
  int loopback_output_bit{-1};
  int loopback_input_bit{-1};
  /// The object holding the counter of the SYNC of the last feedback sample.
  std::uint16_t sync_echo_index{0x2F00};
  /// The node's clock in seconds; empty: the steady clock. Tests pass a manual
  /// clock to assert on simulated time (the thread still polls every 2 ms).
  std::function<double()> clock{};

  /// Options for one stage axis: dynamics given in millimetres, converted
  /// with `scaling` (reverse ignored: the model is symmetric).
  static SimulatedDs402NodeOptions ForAxis(std::uint8_t node_id, const AxisScaling& scaling,
                                           const MotorDynamicsParams& dynamics_mm,
                                           double initial_position_mm = 0.0);
  /// @throws atc::Error naming the field, value and rule.
  void Validate() const;
};

/// What a test can observe of a node (a consistent snapshot).
struct SimulatedNodeSnapshot {
  canopen::NmtState nmt_state{canopen::NmtState::kBootUp};
  Ds402State state{Ds402State::kNotReadyToSwitchOn};
  std::uint16_t statusword{0};
  std::uint16_t controlword{0};
  std::int8_t mode{0};              ///< 0x6061.
  std::int32_t position_counts{0};  ///< 0x6064.
  double velocity_counts_per_s{0.0};
  std::int32_t target_counts{0};  ///< 0x607A.
  bool has_first_enabled_target{false};
  /// The target of the first SYNC after the last entry into Operation Enabled.
  std::int32_t first_enabled_target_counts{0};
  std::int32_t position_at_enable_counts{0};  ///< Actual position at that moment.
  std::uint64_t frames_received{0};           ///< Every frame taken from the transport.
  std::uint64_t syncs{0};
  std::uint64_t rpdos{0};
  std::uint64_t tpdos{0};
  std::uint64_t sdo_requests{0};
  std::uint64_t emcys{0};
  std::uint64_t fault_resets{0};  ///< Accepted rising edges of controlword bit 7.
  std::uint64_t boot_ups{0};
  std::uint16_t last_emcy_code{0};
  std::uint16_t heartbeat_ms{0};               ///< 0x1017.
  std::uint8_t interpolation_period_value{0};  ///< 0x60C2:01.
  std::int8_t interpolation_period_index{0};   ///< 0x60C2:02.
  bool muted{false};
  double clock_s{0.0};               ///< Node clock at its last timer run (after it).
  double state_entered_s{0.0};       ///< Node clock when `state` was entered.
  std::uint32_t digital_outputs{0};  ///< 0x60FE:01 AND 0x60FE:02: the output pins.
  std::uint32_t digital_inputs{0};   ///< 0x60FD as last sampled.
  std::uint32_t consumer_entry{0};   ///< 0x1016:01.
  bool master_supervised{false};     ///< The consumer heartbeat runs (a heartbeat came).
  double master_heartbeat_s{0.0};    ///< Node clock of the master's last heartbeat.
  std::uint64_t master_losses{0};    ///< Consumer heartbeat events.
  double master_lost_s{0.0};         ///< Node clock of the last event.
};

/// The node. Start() launches its thread; the destructor stops it.
class SimulatedDs402Node {
 public:
  /// @throws atc::Error when `transport` is null or the options are invalid.
  SimulatedDs402Node(std::unique_ptr<CanTransport> transport,
                     const SimulatedDs402NodeOptions& options);
  ~SimulatedDs402Node();
  SimulatedDs402Node(const SimulatedDs402Node&) = delete;
  SimulatedDs402Node& operator=(const SimulatedDs402Node&) = delete;

  /// Powers the node on: boot-up after boot_time_s, then pre-operational.
  void Start();
  void Stop() noexcept;

  // --- fault injection (any thread; carried out by the node's thread) ---
  /// Raises a fault with EMCY `code`. A persistent fault cannot be reset until
  /// ClearFaultCondition().
  void InjectFault(std::uint16_t emcy_code, bool persistent = false);
  void ClearFaultCondition();
  /// Muted: sends nothing and ignores everything (a pulled cable, lost power).
  void SetMuted(bool muted);
  /// Stuck outputs: the digital outputs keep their present level whatever is
  /// written or dropped (a welded relay, a shorted output stage, a firmware
  /// that does not act on 0x60FE:01); false repairs them.
  void StickOutputs(bool stuck);
  /// Feedback lag: from the next SYNC on, the synchronous TPDOs built at SYNC
  /// c leave at SYNC c + syncs (each SYNC is still answered by one set of
  /// TPDOs, so no SYNC goes without answer once the lag is filled); 0 sends
  /// them at their own SYNC again (the late ones are dropped).
  void SetFeedbackLag(int syncs);
  /// Power cycle: object dictionary back to defaults (the axis keeps its
  /// mechanical position), boot-up message after boot_time_s.
  void PowerCycle();

  SimulatedNodeSnapshot snapshot() const;
  const SimulatedDs402NodeOptions& options() const { return options_; }

  class Impl;

 private:
  SimulatedDs402NodeOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace atc::hw
