#pragma once
/// @file
/// Hardware seams of the ATC pipeline (Fig. 2 of the paper): the motor side
/// (MC) and the tracking side. Implementations live in hw/ (SocketCAN/CANopen,
/// simulated stage, OpenIGTLink, simulated camera); in-memory fakes in tests.
///
/// Lifecycle calls (Configure/Activate) may block and throw atc::Error with
/// context. Real-time calls (Read/Write/Latest) are noexcept, never allocate,
/// and report problems through their return value (ros2_control style).

#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "atc/geometry/rigid_transform.h"

namespace atc::pipeline {

/// Result of a real-time hardware call.
enum class HwStatus : std::uint8_t {
  kOk = 0,      ///< Data valid / command accepted.
  kNoData = 1,  ///< Nothing new this cycle (not an error by itself).
  kError = 2,   ///< A fault: the pipeline latches the safe state.
};

/// Fault bits reported by a motor bus (several may be set at once).
enum MotorFault : std::uint32_t {
  kFaultNone = 0,
  kFaultOverCurrent = 1u << 0,
  kFaultVoltage = 1u << 1,
  kFaultTemperature = 1u << 2,
  kFaultLimitSwitch = 1u << 3,
  kFaultFollowingError = 1u << 4,
  kFaultI2t = 1u << 5,
  kFaultCommunication = 1u << 6,
  kFaultHeartbeatLost = 1u << 7,
  kFaultBusOff = 1u << 8,
  kFaultDriveState = 1u << 9,  ///< Drive left Operation Enabled unexpectedly.
  kFaultSoftwareLimit = 1u << 10,
  kFaultSpindle = 1u << 11,  ///< The spindle output's read-back does not follow its command.
  kFaultOther = 1u << 31,
};

/// The names of the MotorFault bits set in `faults`, in bit order and
/// comma-separated ("over-current, limit switch"); bits without a name are
/// shown in hex ("bits 0x1000"), kFaultNone as "none". For messages and the
/// status line of `atc run`; it allocates, so real-time calls never use it.
std::string MotorFaultNames(std::uint32_t faults);

/// Joint feedback of the three axes. Units per joint as the kinematic model
/// defines them: millimetres for linear joints, radians for rotational ones.
struct JointState {
  Eigen::Vector3d position{Eigen::Vector3d::Zero()};
  Eigen::Vector3d velocity{Eigen::Vector3d::Zero()};  ///< Per second.
  double stamp_s{0.0};                                ///< Loop-clock time of the measurement.
  std::uint32_t faults{kFaultNone};                   ///< MotorFault bits.
  bool enabled{false};                                ///< All drives in Operation Enabled.
  /// Spindle enable as the backend reads it back (the actual state; false: off).
  bool spindle_on{false};
};

/// The motor controller (MC) seam: three joint drives plus the spindle power.
class MotorBus {
 public:
  virtual ~MotorBus() = default;
  /// Human-readable backend description, e.g. "socketcan:can0 (3 nodes)".
  virtual std::string Describe() const = 0;
  /// Brings communication up and identifies/configures every drive.
  /// @throws atc::Error naming the node and object on failure.
  virtual void Configure() = 0;
  /// Enables the drives; the first setpoint equals the actual position.
  /// @throws atc::Error on timeout or fault.
  virtual void Activate() = 0;
  /// Stops motion, powers the spindle off and disables the drives.
  virtual void Deactivate() noexcept = 0;
  /// Latest joint feedback (real-time).
  virtual HwStatus Read(double t_s, JointState* state) noexcept = 0;
  /// Commands joint setpoints and spindle speed for this cycle (real-time).
  /// spindle_rpm = 0 means power off.
  virtual HwStatus Write(double t_s, const Eigen::Vector3d& joint_setpoint,
                         double spindle_rpm) noexcept = 0;
  /// Attempts a fault reset (real-time safe); returns true when cleared.
  virtual bool ResetFaults() noexcept = 0;
  /// The backend's own short reason for its latest latched fault ("CAN
  /// bus-off", "drive EMCY"), "" when it gives none (the default, so fakes
  /// and simulated stages need nothing). Real-time safe: the pointer is to
  /// static storage (a string literal), so it stays valid after later calls
  /// and may be handed to another thread.
  virtual const char* fault_reason() const noexcept { return ""; }
};

/// Which tracked rigid body a pose belongs to.
enum class TrackedBody : std::uint8_t {
  kDevice = 0,   ///< Marker on the device handle (frame D).
  kBone = 1,     ///< Reference marker on the bone or foam block (frame K).
  kPointer = 2,  ///< Digitizing pointer.
};
inline constexpr int kNumTrackedBodies = 3;

/// One tracker measurement X_WM: the pose of a marker M (any tracked body) in the camera W.
struct TrackedPose {
  geometry::RigidTransform X_WM{};
  double stamp_s{0.0};        ///< Acquisition time on the loop clock.
  std::uint64_t sequence{0};  ///< Increases with every new frame of this body.
  bool visible{false};        ///< False while the marker is occluded.
};

/// The tracking seam: the newest pose of each body, non-blocking.
class TrackerSource {
 public:
  virtual ~TrackerSource() = default;
  virtual std::string Describe() const = 0;
  /// Starts acquisition (threads, sockets). @throws atc::Error on failure.
  virtual void Start() = 0;
  virtual void Stop() noexcept = 0;
  /// Copies the newest pose of `body` observed at or before loop time t_s.
  /// Returns kNoData when the body was never seen.
  virtual HwStatus Latest(TrackedBody body, double t_s, TrackedPose* pose) noexcept = 0;
};

}  // namespace atc::pipeline
