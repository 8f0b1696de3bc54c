// atc calibrate pivot|register|burr|homing: the calibration steps of the
// table-top prototype (paper Sec. 2.7) from recorded tracker data, each
// updating only its part of the calibration file that `atc run` reads.
//
//   atc calibrate pivot RECORD.csv    --calibration cal.json   -> r_A_mm, pivot_rms_mm
//   atc calibrate register PAIRS.csv  --calibration cal.json   -> X_CA, registration_rms_mm
//   atc calibrate burr --radius-mm R  --calibration cal.json   -> burr_radius_mm
//   atc calibrate homing --offsets-mm X,Y,Z --calibration cal.json -> homing_offsets_mm
//
// `--calibration FILE` reads an existing file and rewrites it; `--out FILE`
// writes elsewhere (from the `--calibration` file if given, otherwise from a
// new calibration whose other parts hold their defaults). Record formats:
//
//   pivot:    header t_s,qw,qx,qy,qz,x_mm,y_mm,z_mm; one row per tracker frame
//             of the device marker pose X_WD (unit quaternion w-first, position
//             in mm) while the burr centre rests in a fixed divot.
//   register: header x_A_mm,y_A_mm,z_A_mm,x_C_mm,y_C_mm,z_C_mm; one row per
//             point, measured by the tracker in the device-marker frame (D, the
//             paper's A; the column names keep the paper's letter) and known
//             from the stage (C).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "atc/calibration/calibration_file.h"
#include "atc/calibration/pivot.h"
#include "atc/calibration/registration.h"
#include "atc/common/csv.h"
#include "atc/common/error.h"

#include "command.h"

namespace atc::app {
namespace {

namespace fs = std::filesystem;

/// A quaternion whose norm differs from 1 by more than this is a recording
/// error, not rounding (exported quaternions carry at least 4 digits).
constexpr double kQuaternionNormTolerance = 1e-3;

struct Target {
  std::string calibration;  ///< --calibration: the file read (and rewritten without --out).
  std::string out;          ///< --out: the file written instead.
};

struct PivotArgs {
  Target target;
  std::string record;
  calibration::PivotOptions options;
  double max_rms_mm{1.0};
};

struct RegisterArgs {
  Target target;
  std::string record;
  calibration::RegistrationOptions options;
  double max_rms_mm{1.0};
};

struct BurrArgs {
  Target target;
  std::string radius;
};

struct HomingArgs {
  Target target;
  std::vector<double> offsets_mm;
};

calibration::CalibrationData Load(const Target& t) {
  ATC_THROW_UNLESS(!t.calibration.empty() || !t.out.empty(),
                   "give --calibration FILE (update it) or --out FILE (write a new one)");
  if (t.calibration.empty()) return calibration::CalibrationData{};
  return calibration::ReadCalibrationFile(t.calibration);
}

void Save(const Target& t, calibration::CalibrationData data) {
  const std::string path = t.out.empty() ? t.calibration : t.out;
  data.created = calibration::CurrentUtcTimestamp();
  calibration::WriteCalibrationFile(path, data);
  std::printf("wrote %s\n", path.c_str());
}

void AddTarget(CLI::App* cmd, Target* t) {
  cmd->add_option("--calibration", t->calibration,
                  "Calibration file to update (only this step's fields change)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", t->out,
                  "Write here instead (from --calibration if given, else from defaults)");
}

std::string Residuals(const std::vector<double>& r) {
  std::ostringstream os;
  os.precision(3);
  for (std::size_t i = 0; i < r.size(); ++i) os << (i == 0 ? "" : " ") << std::fixed << r[i];
  return os.str();
}

// Reads X_WD poses (see the file comment); every bad row names file and line.
std::vector<geometry::RigidTransform> ReadPivotRecord(const std::string& path) {
  NumericTableOptions o;
  o.required_columns = {"t_s", "qw", "qx", "qy", "qz", "x_mm", "y_mm", "z_mm"};
  const NumericTable table = ReadNumericTable(path, o);
  std::size_t col[8];
  for (std::size_t i = 0; i < 8; ++i) col[i] = *table.FindColumn(o.required_columns[i]);
  std::vector<geometry::RigidTransform> poses;
  for (std::size_t r = 0; r < table.rows(); ++r) {
    const Eigen::Quaterniond q(table.at(r, col[1]), table.at(r, col[2]), table.at(r, col[3]),
                               table.at(r, col[4]));
    ATC_THROW_UNLESS(std::abs(q.norm() - 1.0) <= kQuaternionNormTolerance,
                     path << ":" << table.line_numbers[r] << ": quaternion (qw,qx,qy,qz) has norm "
                          << q.norm() << ", expected 1 within " << kQuaternionNormTolerance);
    const Eigen::Vector3d p(table.at(r, col[5]), table.at(r, col[6]), table.at(r, col[7]));
    poses.emplace_back(q.normalized().toRotationMatrix(), p);
  }
  return poses;
}

void RunPivot(const PivotArgs& args) {
  calibration::CalibrationData data = Load(args.target);
  const auto poses = ReadPivotRecord(args.record);
  calibration::PivotResult r;
  try {
    r = calibration::PivotCalibration(poses, args.options);
  } catch (const atc::Error& e) {
    throw Error(args.record + ": pivot calibration refused: " + e.what());
  }
  std::printf("pivot %s: %zu poses, rotation spread %.1f deg\n", args.record.c_str(), poses.size(),
              r.rotation_spread_deg);
  std::printf("  p_DH_D (home burr centre in the device marker, r_A) [%.4f %.4f %.4f] mm\n",
              r.p_DH_D.x(), r.p_DH_D.y(), r.p_DH_D.z());
  std::printf("  pivot point in the camera [%.4f %.4f %.4f] mm\n", r.p_WP_W.x(), r.p_WP_W.y(),
              r.p_WP_W.z());
  std::printf("  residuals rms %.4f mm, max %.4f mm\n", r.rms_mm, r.max_residual_mm);
  ATC_THROW_UNLESS(r.rms_mm <= args.max_rms_mm,
                   args.record << ": pivot residual rms " << r.rms_mm << " mm > --max-rms-mm "
                               << args.max_rms_mm
                               << ": the burr slipped in the divot or a marker was misread "
                                  "(nothing written)");
  data.p_DH_D = r.p_DH_D;
  data.pivot_rms_mm = r.rms_mm;
  Save(args.target, data);
}

void RunRegister(const RegisterArgs& args) {
  calibration::CalibrationData data = Load(args.target);
  NumericTableOptions o;
  o.required_columns = {"x_A_mm", "y_A_mm", "z_A_mm", "x_C_mm", "y_C_mm", "z_C_mm"};
  const NumericTable table = ReadNumericTable(args.record, o);
  std::size_t col[6];
  for (std::size_t i = 0; i < 6; ++i) col[i] = *table.FindColumn(o.required_columns[i]);
  std::vector<Eigen::Vector3d> p_D, p_C;
  for (std::size_t r = 0; r < table.rows(); ++r) {
    p_D.emplace_back(table.at(r, col[0]), table.at(r, col[1]), table.at(r, col[2]));
    p_C.emplace_back(table.at(r, col[3]), table.at(r, col[4]), table.at(r, col[5]));
  }
  calibration::RegistrationResult r;
  try {
    r = calibration::RegisterPointPairs(p_D, p_C, args.options);
  } catch (const atc::Error& e) {
    throw Error(args.record + ": registration refused: " + e.what());
  }
  const Eigen::Matrix3d& R = r.X_CD.rotation();
  const Eigen::Vector3d& t = r.X_CD.translation();
  std::printf("register %s: %zu point pairs\n", args.record.c_str(), p_D.size());
  for (int i = 0; i < 3; ++i) {
    std::printf("  X_CD [%9.6f %9.6f %9.6f | %10.4f mm]\n", R(i, 0), R(i, 1), R(i, 2), t[i]);
  }
  std::printf("  residuals rms %.4f mm, max %.4f mm: %s\n", r.rms_mm, r.max_residual_mm,
              Residuals(r.residuals_mm).c_str());
  ATC_THROW_UNLESS(r.rms_mm <= args.max_rms_mm,
                   args.record << ": registration residual rms " << r.rms_mm
                               << " mm > --max-rms-mm " << args.max_rms_mm
                               << ": a point pair is mismatched or mis-measured (nothing written)");
  data.X_CD = r.X_CD;
  data.registration_rms_mm = r.rms_mm;
  Save(args.target, data);
}

void RunBurr(const BurrArgs& args) {
  calibration::CalibrationData data = Load(args.target);
  data.burr_radius_mm = calibration::ParseBurrRadius(args.radius);
  std::printf("burr radius %.4f mm\n", data.burr_radius_mm);
  Save(args.target, data);
}

void RunHoming(const HomingArgs& args) {
  calibration::CalibrationData data = Load(args.target);
  ATC_THROW_UNLESS(args.offsets_mm.size() == 3,
                   "--offsets-mm: expected three values X,Y,Z, got " << args.offsets_mm.size());
  for (int i = 0; i < 3; ++i) {
    ATC_THROW_UNLESS(std::isfinite(args.offsets_mm[static_cast<std::size_t>(i)]),
                     "--offsets-mm: value " << i << " is not finite");
    data.homing_offsets_mm[i] = args.offsets_mm[static_cast<std::size_t>(i)];
  }
  std::printf("homing offsets [%.4f %.4f %.4f] mm\n", data.homing_offsets_mm.x(),
              data.homing_offsets_mm.y(), data.homing_offsets_mm.z());
  Save(args.target, data);
}

void Setup(CLI::App& root) {
  CLI::App* cmd = root.add_subcommand(
      "calibrate", "Calibration steps from recorded tracker data: write the calibration file");
  cmd->require_subcommand(1);

  auto pivot = std::make_shared<PivotArgs>();
  CLI::App* p = cmd->add_subcommand(
      "pivot",
      "Pivot calibration: p_DH_D (r_A) from device-marker poses (t_s,qw,qx,qy,qz,x_mm,y_mm,z_mm)");
  p->add_option("record", pivot->record, "Recorded poses X_WD (CSV)")
      ->required()
      ->check(CLI::ExistingFile);
  AddTarget(p, &pivot->target);
  p->add_option("--min-spread-deg", pivot->options.min_rotation_spread_deg,
                "Required rotation spread (deg)")
      ->check(CLI::Range(0.0, 180.0));
  p->add_option("--min-poses", pivot->options.min_poses, "Minimum number of poses")
      ->check(CLI::Range(3, 1000000));
  p->add_option("--max-rms-mm", pivot->max_rms_mm, "Refuse a residual rms above this (mm)")
      ->check(CLI::Range(0.0, calibration::kMaxCalibrationRmsMm));
  p->callback([pivot] { RunPivot(*pivot); });

  auto reg = std::make_shared<RegisterArgs>();
  CLI::App* r = cmd->add_subcommand(
      "register",
      "Registration X_CD (F_CA) from point pairs (x_A_mm,y_A_mm,z_A_mm,x_C_mm,y_C_mm,z_C_mm)");
  r->add_option("record", reg->record, "Point pairs (CSV)")->required()->check(CLI::ExistingFile);
  AddTarget(r, &reg->target);
  r->add_option("--min-line-deviation-mm", reg->options.min_line_deviation_mm,
                "Refuse points closer than this to one line (mm)")
      ->check(CLI::Range(0.0, 1000.0));
  r->add_option("--max-rms-mm", reg->max_rms_mm, "Refuse a residual rms above this (mm)")
      ->check(CLI::Range(0.0, calibration::kMaxCalibrationRmsMm));
  r->callback([reg] { RunRegister(*reg); });

  auto burr = std::make_shared<BurrArgs>();
  CLI::App* b = cmd->add_subcommand("burr", "Set the burr radius");
  b->add_option("--radius-mm", burr->radius, "Burr radius (mm), (0, 10]")->required();
  AddTarget(b, &burr->target);
  b->callback([burr] { RunBurr(*burr); });

  auto homing = std::make_shared<HomingArgs>();
  CLI::App* h = cmd->add_subcommand(
      "homing", "Set the homing record: joint positions of the negative limit switches");
  h->add_option("--offsets-mm", homing->offsets_mm, "X,Y,Z (mm)")->required()->delimiter(',');
  AddTarget(h, &homing->target);
  h->callback([homing] { RunHoming(*homing); });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
