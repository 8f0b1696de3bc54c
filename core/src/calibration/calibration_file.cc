#include "atc/calibration/calibration_file.h"

#include <charconv>
#include <cmath>
#include <ctime>
#include <sstream>

#include <Eigen/SVD>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/json_fields.h"

namespace atc::calibration {
namespace {

constexpr std::string_view kFormat = "atc-calibration";
constexpr int kVersion = 1;
/// Bound on coordinates (translation of X_CD, homing offsets), mm.
constexpr double kMaxCoordinateMm = 10000.0;
/// Orthonormality accepted on load. Beyond kExactRotationTolerance (values
/// rounded by hand) the rotation is projected onto the nearest rotation, so
/// downstream code always gets an exact one; below it the values are kept, so
/// that reading and rewriting a file reproduces it byte for byte.
constexpr double kRotationTolerance = 1e-6;
constexpr double kExactRotationTolerance = 1e-12;
const FieldRange kRmsRange = FieldRange::Closed(0.0, kMaxCalibrationRmsMm);

const std::initializer_list<std::string_view> kFields = {
    "format",       "version",        "created",          "X_CA", "registration_rms_mm", "r_A_mm",
    "pivot_rms_mm", "burr_radius_mm", "homing_offsets_mm"};

// Validation of the data on save, in the reader's wording (json_fields.h), so
// that a value refused on load and on save reads the same.
class Checker {
 public:
  explicit Checker(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(std::string_view field, const std::string& what) const {
    throw Error(source_ + ": field '" + std::string(field) + "': " + what);
  }

  void Range(std::string_view field, double v, const FieldRange& range) const {
    if (!range.Contains(v)) {
      Fail(field, "expected a number " + range.Text() + ", got " + JsonFields::Shown(v));
    }
  }

  void Vector(std::string_view field, const Eigen::Vector3d& v, double max_abs) const {
    for (int i = 0; i < 3; ++i) {
      Range(std::string(field) + "[" + std::to_string(i) + "]", v[i],
            FieldRange::Closed(-max_abs, max_abs));
    }
  }

  void Rotation(std::string_view field, const Eigen::Matrix3d& R) const {
    const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    const double det = R.determinant();
    if (!R.allFinite() || !(orth <= kRotationTolerance) || !(det > 0.0)) {
      std::ostringstream os;
      os << "is not a rotation matrix (max |R^T R - I| = " << orth << ", tolerance "
         << kRotationTolerance << "; det = " << det << ", must be > 0)";
      Fail(field, os.str());
    }
  }

  void HomeDistance(const Eigen::Vector3d& p_DH_D) const {
    if (!p_DH_D.allFinite() || !(p_DH_D.norm() <= kMaxHomeDistanceMm)) {
      std::ostringstream os;
      os << "has length " << p_DH_D.norm() << " mm, expected a length in [0, " << kMaxHomeDistanceMm
         << "]";
      Fail("r_A_mm", os.str());
    }
  }

  void All(const CalibrationData& d) const {
    Rotation("X_CA.rotation", d.X_CD.rotation());
    Vector("X_CA.translation_mm", d.X_CD.translation(), kMaxCoordinateMm);
    Range("registration_rms_mm", d.registration_rms_mm, kRmsRange);
    HomeDistance(d.p_DH_D);
    Range("pivot_rms_mm", d.pivot_rms_mm, kRmsRange);
    Range("burr_radius_mm", d.burr_radius_mm, BurrRadiusRange());
    Vector("homing_offsets_mm", d.homing_offsets_mm, kMaxCoordinateMm);
    if (d.created.empty()) Fail("created", "expected a non-empty time string");
  }

 private:
  std::string source_;
};

nlohmann::ordered_json VectorJson(const Eigen::Vector3d& v) {
  return nlohmann::ordered_json::array({v[0], v[1], v[2]});
}

Eigen::Vector3d Vector3(const JsonFields& f, std::string_view key, double max_abs) {
  const std::vector<double> v = f.Numbers(key, 3, FieldRange::Closed(-max_abs, max_abs));
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

// Nearest rotation in the Frobenius norm (polar decomposition by SVD).
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& M) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) D(2, 2) = -1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

}  // namespace

void CheckBurrRadius(double radius_mm, std::string_view what) {
  ATC_THROW_UNLESS(
      BurrRadiusRange().Contains(radius_mm),
      what << " = " << radius_mm << " out of range " << BurrRadiusRange().Interval() << " mm");
}

double ParseBurrRadius(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) text.remove_suffix(1);
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  ATC_THROW_UNLESS(!text.empty() && ec == std::errc() && ptr == text.data() + text.size(),
                   "burr radius '" << std::string(text) << "' is not a number (mm)");
  CheckBurrRadius(value, "burr radius");
  return value;
}

std::string CurrentUtcTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &utc);
  return buf;
}

namespace {

std::string ToJson(const CalibrationData& data, const std::string& source_name) {
  Checker(source_name).All(data);
  nlohmann::ordered_json root;
  root["format"] = kFormat;
  root["version"] = kVersion;
  root["created"] = data.created;
  nlohmann::ordered_json rotation = nlohmann::ordered_json::array();
  for (int r = 0; r < 3; ++r) rotation.push_back(VectorJson(data.X_CD.rotation().row(r)));
  root["X_CA"]["rotation"] = std::move(rotation);
  root["X_CA"]["translation_mm"] = VectorJson(data.X_CD.translation());
  root["registration_rms_mm"] = data.registration_rms_mm;
  root["r_A_mm"] = VectorJson(data.p_DH_D);
  root["pivot_rms_mm"] = data.pivot_rms_mm;
  root["burr_radius_mm"] = data.burr_radius_mm;
  root["homing_offsets_mm"] = VectorJson(data.homing_offsets_mm);
  return root.dump(2) + "\n";
}

}  // namespace

std::string CalibrationToJson(const CalibrationData& data) { return ToJson(data, "calibration"); }

CalibrationData CalibrationFromJson(std::string_view text, const std::string& source_name) {
  const auto root = ParseExternalJson<nlohmann::json>(text, source_name);
  const JsonFields f(root, source_name);
  f.RejectUnknown(kFields);
  const std::string format = f.String("format");
  if (format != kFormat) f.Expected("format", "'" + std::string(kFormat) + "'", format);
  if (f.Integer("version", 0, 1 << 30) != kVersion) {
    f.Fail("version", "expected " + std::to_string(kVersion) +
                          " (the only version this toolkit reads), got " +
                          JsonFields::Shown(f.Value("version")));
  }

  CalibrationData d;
  d.created = f.String("created");
  const JsonFields x_ca = f.Object("X_CA");
  x_ca.RejectUnknown({"rotation", "translation_mm"});
  const std::vector<double> m = x_ca.Matrix("rotation", 3, 3, FieldRange::Any());
  const Eigen::Matrix3d R =
      Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(m.data());
  const Checker check(source_name);
  check.Rotation("X_CA.rotation", R);
  const Eigen::Vector3d t = Vector3(x_ca, "translation_mm", kMaxCoordinateMm);
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  d.X_CD = geometry::RigidTransform(orth <= kExactRotationTolerance ? R : NearestRotation(R), t);
  d.registration_rms_mm = f.Number("registration_rms_mm", kRmsRange);
  d.p_DH_D = Vector3(f, "r_A_mm", kMaxHomeDistanceMm);
  check.HomeDistance(d.p_DH_D);
  d.pivot_rms_mm = f.Number("pivot_rms_mm", kRmsRange);
  d.burr_radius_mm = f.Number("burr_radius_mm", BurrRadiusRange());
  d.homing_offsets_mm = Vector3(f, "homing_offsets_mm", kMaxCoordinateMm);
  check.All(d);
  return d;
}

void WriteCalibrationFile(const std::filesystem::path& path, const CalibrationData& data) {
  WriteFileAtomically(path, ToJson(data, path.string()));
}

CalibrationData ReadCalibrationFile(const std::filesystem::path& path) {
  return CalibrationFromJson(ReadFileToString(path), path.string());
}

}  // namespace atc::calibration
