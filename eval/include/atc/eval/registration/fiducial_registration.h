#pragma once
/// @file
/// Paired-point registration of a digitised cloud to its plan: the fiducial
/// divots of the block, known in the plan frame K (NOMINAL.csv) and digitised
/// in the cloud frame S (CLOUD.csv, same order), give X_KS in closed form
/// (Horn/Umeyama, atc::calibration::RegisterPointPairs). The fiducial
/// registration error FRE is the RMS of the residuals |X_KS p_S - p_K|.

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "atc/calibration/registration.h"
#include "atc/geometry/rigid_transform.h"

namespace atc::eval::registration {

/// Reads fiducials from a CSV with columns x_mm,y_mm,z_mm (header optional;
/// any delimited-text cloud file, see ReadPointCloud), in mm.
/// @throws atc::Error naming the file (and line) when it cannot be read.
std::vector<Eigen::Vector3d> ReadFiducials(const std::filesystem::path& path);

/// Result of RegisterFiducials.
struct FiducialRegistration {
  geometry::RigidTransform X_KS{};  ///< Pose of the cloud frame S in the plan frame K.
  double fre_mm{0.0};               ///< RMS fiducial registration error.
  double max_residual_mm{0.0};
  std::vector<double> residuals_mm{};  ///< One per fiducial pair, in file order.
};

/// Registers the cloud fiducials p_S onto the plan fiducials p_K.
/// @param nominal_name, cloud_name the two files, used in every message.
/// @throws atc::Error naming the files: counts differ, fewer than 3 pairs,
///         the points of one file collinear (the rotation about the line is
///         undetermined), duplicates or non-finite coordinates.
FiducialRegistration RegisterFiducials(const std::vector<Eigen::Vector3d>& p_K,
                                       const std::vector<Eigen::Vector3d>& p_S,
                                       const std::string& nominal_name,
                                       const std::string& cloud_name,
                                       const calibration::RegistrationOptions& options = {});

/// Reads the plan's fiducials (NOMINAL.csv), then the cloud's (CLOUD.csv), in
/// that order so that the message for two bad files is the same on every
/// compiler, and registers them (RegisterFiducials, naming the two files).
/// @throws atc::Error naming the file (and line) or both files.
FiducialRegistration RegisterFiducialFiles(const std::filesystem::path& nominal_csv,
                                           const std::filesystem::path& cloud_csv,
                                           const calibration::RegistrationOptions& options = {});

/// X as the 16 entries of its 4x4 matrix, row-major: the "X_KS" field of every
/// registration object the toolkit writes (`atc eval mesh`, `atc eval volume`,
/// the scan study).
nlohmann::ordered_json TransformJson(const geometry::RigidTransform& X);

}  // namespace atc::eval::registration
