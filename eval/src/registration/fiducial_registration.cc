#include "atc/eval/registration/fiducial_registration.h"

#include "atc/common/error.h"
#include "atc/eval/cloud_io.h"

namespace atc::eval::registration {

std::vector<Eigen::Vector3d> ReadFiducials(const std::filesystem::path& path) {
  const PointCloud cloud = ReadPointCloud(path);
  std::vector<Eigen::Vector3d> p;
  p.reserve(static_cast<std::size_t>(cloud.points_mm.cols()));
  for (Eigen::Index i = 0; i < cloud.points_mm.cols(); ++i) p.push_back(cloud.points_mm.col(i));
  return p;
}

FiducialRegistration RegisterFiducials(const std::vector<Eigen::Vector3d>& p_K,
                                       const std::vector<Eigen::Vector3d>& p_S,
                                       const std::string& nominal_name,
                                       const std::string& cloud_name,
                                       const calibration::RegistrationOptions& options) {
  options.Validate();
  ATC_THROW_UNLESS(p_K.size() == p_S.size(),
                   "fiducials: " << nominal_name << " has " << p_K.size() << " points but "
                                 << cloud_name << " has " << p_S.size()
                                 << "; they must list the same fiducials in the same order");
  ATC_THROW_UNLESS(p_K.size() >= 3, "fiducials: " << nominal_name << " and " << cloud_name
                                                  << " hold " << p_K.size()
                                                  << " pairs; at least 3 are needed");
  for (const auto& [p, name] : {std::pair{&p_K, &nominal_name}, std::pair{&p_S, &cloud_name}}) {
    // Checked here first (RegisterPointPairs checks it too) so that the
    // message names the file.
    const double line_rms = calibration::LineRmsMm(*p);
    ATC_THROW_UNLESS(line_rms >= options.min_line_deviation_mm,
                     *name << ": the fiducials are collinear (RMS distance " << line_rms
                           << " mm from their best-fit line, minimum "
                           << options.min_line_deviation_mm
                           << " mm); the rotation about that line is undetermined");
  }
  calibration::RegistrationResult r;
  try {
    r = calibration::RegisterPointPairs(p_S, p_K, options);
  } catch (const Error& e) {
    // p_D is the cloud's file, p_C the plan's.
    throw Error("fiducials " + nominal_name + " (p_C) and " + cloud_name + " (p_D): " + e.what());
  }
  FiducialRegistration out;
  out.X_KS = r.X_CD;
  out.fre_mm = r.rms_mm;
  out.max_residual_mm = r.max_residual_mm;
  out.residuals_mm = r.residuals_mm;
  return out;
}

FiducialRegistration RegisterFiducialFiles(const std::filesystem::path& nominal_csv,
                                           const std::filesystem::path& cloud_csv,
                                           const calibration::RegistrationOptions& options) {
  const std::vector<Eigen::Vector3d> p_K = ReadFiducials(nominal_csv);
  const std::vector<Eigen::Vector3d> p_S = ReadFiducials(cloud_csv);
  return RegisterFiducials(p_K, p_S, nominal_csv.string(), cloud_csv.string(), options);
}

nlohmann::ordered_json TransformJson(const geometry::RigidTransform& X) {
  const Eigen::Matrix4d m = X.matrix();
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) a.push_back(m(i, j));
  }
  return a;
}

}  // namespace atc::eval::registration
