#pragma once
/// @file
/// The calibration file of the table-top prototype (Sec. 2.7: homing, F_CA,
/// home position r_A, burr radius), stored as JSON:
///
///   {
///     "format": "atc-calibration",
///     "version": 1,
///     "created": "2024-05-01T12:00:00Z",
///     "X_CA": {"rotation": [[r00, r01, r02], [r10, ...], [...]],
///              "translation_mm": [x, y, z]},
///     "registration_rms_mm": 0.12,
///     "r_A_mm": [x, y, z],
///     "pivot_rms_mm": 0.2,
///     "burr_radius_mm": 2.5,
///     "homing_offsets_mm": [x, y, z]
///   }
///
/// The keys keep the paper's names (labs compare the file with the paper); in
/// code they are CalibrationData::X_CD and p_DH_D (docs/frames.md). "X_CA" is
/// the pose of the device marker D in the stage frame C (p_C = X_CD * p_D, see
/// registration.h); "r_A_mm" is the burr centre at the home position H in the
/// device-marker frame D (pivot.h); homing_offsets_mm are the joint positions of
/// the negative limit switches (homing.h). Every field is required and checked
/// on load; unknown fields are rejected so that a misspelt key is not silently
/// ignored. A rotation within 1e-6 of orthonormal is accepted (hand-rounded
/// values) and projected onto the nearest rotation.

#include <filesystem>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "atc/common/burr.h"
#include "atc/geometry/rigid_transform.h"

namespace atc::calibration {

/// Accepted range of both RMS fields [0, kMaxCalibrationRmsMm] in mm: larger
/// values cannot come from a working calibration.
inline constexpr double kMaxCalibrationRmsMm = 10.0;
/// Accepted |p_DH_D| in mm (marker to burr centre).
inline constexpr double kMaxHomeDistanceMm = 1000.0;

/// Checks a burr radius entered by the user (step 4 of Sec. 2.7).
/// @param what names the value in the message (e.g. "--burr-radius").
/// @throws atc::Error "<what> = <value> out of range (0, 10]" otherwise.
void CheckBurrRadius(double radius_mm, std::string_view what = "burr_radius_mm");

/// Parses a burr radius typed by the user ("2.5"; the whole text must be a
/// number) and checks its range. @throws atc::Error naming the text.
double ParseBurrRadius(std::string_view text);

/// Contents of a calibration file.
struct CalibrationData {
  /// Pose of the device marker D in the stage frame C (key "X_CA", the paper's F_CA).
  geometry::RigidTransform X_CD{};
  double registration_rms_mm{0.0};
  /// Home position H of the burr centre in the device-marker frame D, mm (key
  /// "r_A_mm", the paper's r_A).
  Eigen::Vector3d p_DH_D{Eigen::Vector3d::Zero()};
  double pivot_rms_mm{0.0};
  double burr_radius_mm{2.5};
  /// Joint positions of the negative limit switches, mm.
  Eigen::Vector3d homing_offsets_mm{Eigen::Vector3d::Zero()};
  /// Creation time, ISO 8601 UTC (see CurrentUtcTimestamp).
  std::string created{};
};

/// The current time as "YYYY-MM-DDTHH:MM:SSZ".
std::string CurrentUtcTimestamp();

/// Serialises to pretty JSON (with a trailing newline).
/// @throws atc::Error "calibration: field '<name>' ..." if the data would not
///         pass validation on load.
std::string CalibrationToJson(const CalibrationData& data);

/// Parses and validates the JSON text.
/// @param source_name used in error messages (usually the file path).
/// @throws atc::Error "<source>: field '<name>' ..." for a missing field, a
///         wrong type, a value out of range (with the range), a rotation that
///         is not orthonormal with det +1, a wrong format or version, or an
///         unknown field; "<source>:<line>:<col>: ..." for malformed JSON.
CalibrationData CalibrationFromJson(std::string_view text, const std::string& source_name);

/// Writes the file atomically (atc::WriteFileAtomically).
/// @throws atc::Error as CalibrationToJson but with the path in place of
///         "calibration" (nothing is written then), or naming the path on IO failure.
void WriteCalibrationFile(const std::filesystem::path& path, const CalibrationData& data);

/// Reads and validates a calibration file. @throws atc::Error as
/// CalibrationFromJson, with the path as source name.
CalibrationData ReadCalibrationFile(const std::filesystem::path& path);

}  // namespace atc::calibration
