// Runs the built `atc calibrate pivot|register|burr|homing` on records made
// here from a known ground truth plus noise: the recovered values against the
// truth, the residuals, the refusal of degenerate records (naming the file),
// that each step changes only its fields; then `atc run` homing against the
// record, `atc doctor` on a run config, and the shipped example calibration
// made again from its shipped records.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include "atc/calibration/calibration_file.h"
#include "atc/common/file_io.h"

#include "utils/cli_runner.h"
#include <unistd.h>

namespace atc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

using RunResult = ::atc::testing::CliResult;

class CalibrateCli : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("atc_calibrate_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // Runs `atc <args>` (a command-line fragment, single-quoted paths).
  RunResult Run(const std::string& args) {
    return ::atc::testing::RunCommandLine(ATC_BINARY, args);
  }
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

const Eigen::Vector3d kTip_D(6.0, -18.0, 140.0);
const Eigen::Vector3d kPivot_W(-35.0, 60.0, 950.0);

// Pivot record: poses X_WD with the tip at the pivot, tilted by up to
// `max_tilt_deg` about random horizontal axes (or all about one axis), and
// Gaussian position noise.
std::string PivotRecord(int n, double max_tilt_deg, double noise_mm, bool one_axis,
                        unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_mm);
  const Eigen::Quaterniond base(Eigen::AngleAxisd(3.0, Eigen::Vector3d(1, 0.1, 0).normalized()));
  std::string csv = "t_s,qw,qx,qy,qz,x_mm,y_mm,z_mm\n";
  for (int i = 0; i < n; ++i) {
    const double heading = one_axis ? 0.3 : 2.0 * M_PI * u(rng);
    const double tilt = (-1.0 + 2.0 * u(rng)) * max_tilt_deg * M_PI / 180.0;
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(
            Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(heading), std::sin(heading), 0.0))) *
        base;
    const Eigen::Vector3d p = kPivot_W - q.toRotationMatrix() * kTip_D +
                              (noise_mm > 0 ? Eigen::Vector3d{noise(rng), noise(rng), noise(rng)}
                                            : Eigen::Vector3d::Zero().eval());
    char row[256];
    std::snprintf(row, sizeof(row), "%.3f,%.12f,%.12f,%.12f,%.12f,%.6f,%.6f,%.6f\n", 0.02 * i,
                  q.w(), q.x(), q.y(), q.z(), p.x(), p.y(), p.z());
    csv += row;
  }
  return csv;
}

geometry::RigidTransform TrueX_CD() {
  return geometry::RigidTransform(
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.2, 0.9).normalized()).toRotationMatrix(),
      Eigen::Vector3d(150.0, -40.0, 700.0));
}

// Point pairs: stage points p_C, tracker points p_D = X_CD^-1 p_C + noise.
std::string RegisterRecord(const std::vector<Eigen::Vector3d>& p_C, double noise_mm) {
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, noise_mm);
  const geometry::RigidTransform X_DC = TrueX_CD().inverse();
  std::string csv = "x_A_mm,y_A_mm,z_A_mm,x_C_mm,y_C_mm,z_C_mm\n";
  for (const Eigen::Vector3d& c : p_C) {
    const Eigen::Vector3d a = X_DC * c + Eigen::Vector3d{noise(rng), noise(rng), noise(rng)};
    char row[256];
    std::snprintf(row, sizeof(row), "%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", a.x(), a.y(), a.z(), c.x(),
                  c.y(), c.z());
    csv += row;
  }
  return csv;
}

std::vector<Eigen::Vector3d> CubePoints() {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < 8; ++i) {
    p.emplace_back((i & 1) ? 10.0 : -10.0, (i & 2) ? 10.0 : -10.0, (i & 4) ? 10.0 : -10.0);
  }
  p.emplace_back(0.0, 0.0, 0.0);
  return p;
}

TEST_F(CalibrateCli, PivotRecoversTheTipFromNoisyPoses) {
  constexpr double kNoise = 0.05;
  WriteFileAtomically(P("pivot.csv"), PivotRecord(60, 30.0, kNoise, false));
  const auto r = Run("calibrate pivot " + P("pivot.csv") + " --out " + P("cal.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("residuals rms"));
  const auto cal = calibration::ReadCalibrationFile(P("cal.json"));
  // 60 poses with 0.05 mm noise: the tip within a few noise sigmas / sqrt(N) x
  // the conditioning of the 30 deg spread.
  EXPECT_LT((cal.p_DH_D - kTip_D).norm(), 0.1) << cal.p_DH_D.transpose();
  // Residual distance of 3D noise: about sqrt(3) sigma (less the fitted dofs).
  EXPECT_GT(cal.pivot_rms_mm, 0.6 * std::sqrt(3.0) * kNoise);
  EXPECT_LT(cal.pivot_rms_mm, 1.2 * std::sqrt(3.0) * kNoise);
  // Untouched parts keep their defaults.
  EXPECT_TRUE(cal.X_CD.rotation().isIdentity(0.0));
  EXPECT_EQ(cal.registration_rms_mm, 0.0);
}

TEST_F(CalibrateCli, PivotRefusesDegenerateRecordsNamingTheFile) {
  // Too few poses.
  WriteFileAtomically(P("two.csv"), PivotRecord(2, 30.0, 0.0, false));
  auto r = Run("calibrate pivot " + P("two.csv") + " --out " + P("cal.json"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr(P("two.csv") + ": pivot calibration refused"));
  EXPECT_THAT(r.err, HasSubstr("2 poses, at least min_poses = 3"));
  // Rotations about a single axis: the tip along that axis is undetermined.
  WriteFileAtomically(P("one_axis.csv"), PivotRecord(40, 30.0, 0.0, true));
  r = Run("calibrate pivot " + P("one_axis.csv") + " --out " + P("cal.json"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr(P("one_axis.csv") + ": pivot calibration refused"));
  EXPECT_THAT(r.err, HasSubstr("do not rotate enough"));
  // Too small a tilt.
  WriteFileAtomically(P("small.csv"), PivotRecord(40, 5.0, 0.0, false));
  r = Run("calibrate pivot " + P("small.csv") + " --out " + P("cal.json"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("rotation spread"));
  // A quaternion that is not a rotation, with its line.
  WriteFileAtomically(P("bad_q.csv"),
                      "t_s,qw,qx,qy,qz,x_mm,y_mm,z_mm\n0,1,0,0,0,0,0,0\n"
                      "0.1,0.5,0,0,0,0,0,0\n");
  r = Run("calibrate pivot " + P("bad_q.csv") + " --out " + P("cal.json"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr(P("bad_q.csv") + ":3: quaternion"));
  // A missing column.
  WriteFileAtomically(P("cols.csv"), "t_s,qw,qx,qy,qz,x_mm,y_mm\n0,1,0,0,0,0,0\n");
  r = Run("calibrate pivot " + P("cols.csv") + " --out " + P("cal.json"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr(P("cols.csv")));
  EXPECT_THAT(r.err, HasSubstr("z_mm"));
  // Residuals above --max-rms-mm (the burr slipped): refused.
  WriteFileAtomically(P("noisy.csv"), PivotRecord(60, 30.0, 2.0, false));
  r = Run("calibrate pivot " + P("noisy.csv") + " --out " + P("cal.json"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("pivot residual rms"));
  EXPECT_FALSE(fs::exists(P("cal.json")));  // nothing was written by any of them
  // Neither --calibration nor --out.
  WriteFileAtomically(P("ok.csv"), PivotRecord(60, 30.0, 0.0, false));
  r = Run("calibrate pivot " + P("ok.csv"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("give --calibration FILE"));
}

TEST_F(CalibrateCli, RegisterRecoversX_CAAndRefusesCollinearPoints) {
  constexpr double kNoise = 0.02;
  WriteFileAtomically(P("pairs.csv"), RegisterRecord(CubePoints(), kNoise));
  const auto r = Run("calibrate register " + P("pairs.csv") + " --out " + P("cal.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto cal = calibration::ReadCalibrationFile(P("cal.json"));
  const geometry::RigidTransform truth = TrueX_CD();
  const double angle =
      Eigen::AngleAxisd(cal.X_CD.rotation() * truth.rotation().transpose()).angle();
  EXPECT_LT(angle, 5e-3);
  // Points on the 20 mm cube: the fitted map errs by at most a few noise
  // sigmas at the cube, where the translation is checked.
  for (const Eigen::Vector3d& c : CubePoints()) {
    const Eigen::Vector3d a = truth.inverse() * c;
    EXPECT_LT((cal.X_CD * a - c).norm(), 5 * kNoise);
  }
  EXPECT_GT(cal.registration_rms_mm, 0.3 * std::sqrt(3.0) * kNoise);
  EXPECT_LT(cal.registration_rms_mm, 1.2 * std::sqrt(3.0) * kNoise);
  EXPECT_THAT(r.out, HasSubstr("9 point pairs"));

  std::vector<Eigen::Vector3d> line;
  for (int i = 0; i < 5; ++i) line.emplace_back(2.0 * i, 1.0 * i, -0.5 * i);
  WriteFileAtomically(P("line.csv"), RegisterRecord(line, 0.0));
  const auto bad = Run("calibrate register " + P("line.csv") + " --out " + P("line.json"));
  EXPECT_EQ(bad.code, 1);
  EXPECT_THAT(bad.err, HasSubstr(P("line.csv") + ": registration refused"));
  EXPECT_THAT(bad.err, HasSubstr("collinear"));
  WriteFileAtomically(P("two.csv"), RegisterRecord({line[0], line[1]}, 0.0));
  EXPECT_THAT(Run("calibrate register " + P("two.csv") + " --out " + P("line.json")).err,
              HasSubstr(P("two.csv") + ": registration refused"));
  EXPECT_FALSE(fs::exists(P("line.json")));
}

TEST_F(CalibrateCli, EachStepUpdatesOnlyItsFields) {
  WriteFileAtomically(P("pivot.csv"), PivotRecord(60, 30.0, 0.05, false));
  WriteFileAtomically(P("pairs.csv"), RegisterRecord(CubePoints(), 0.02));
  ASSERT_EQ(Run("calibrate pivot " + P("pivot.csv") + " --out " + P("cal.json")).code, 0);
  const auto after_pivot = calibration::ReadCalibrationFile(P("cal.json"));
  ASSERT_EQ(Run("calibrate register " + P("pairs.csv") + " --calibration " + P("cal.json")).code,
            0);
  const auto after_register = calibration::ReadCalibrationFile(P("cal.json"));
  EXPECT_EQ(after_register.p_DH_D, after_pivot.p_DH_D);
  EXPECT_EQ(after_register.pivot_rms_mm, after_pivot.pivot_rms_mm);
  EXPECT_FALSE(after_register.X_CD.rotation().isIdentity(1e-3));
  ASSERT_EQ(Run("calibrate burr --radius-mm 3.25 --calibration " + P("cal.json")).code, 0);
  ASSERT_EQ(Run("calibrate homing --offsets-mm -14,-13.5,-14.25 --calibration " + P("cal.json") +
                " --out " + P("cal2.json"))
                .code,
            0);
  const auto after_burr = calibration::ReadCalibrationFile(P("cal.json"));
  const auto cal2 = calibration::ReadCalibrationFile(P("cal2.json"));
  EXPECT_EQ(after_burr.burr_radius_mm, 3.25);
  EXPECT_EQ(after_burr.p_DH_D, after_pivot.p_DH_D);
  EXPECT_EQ(after_burr.X_CD.rotation(), after_register.X_CD.rotation());
  EXPECT_EQ(after_burr.homing_offsets_mm, Eigen::Vector3d::Zero());  // --out left it alone
  EXPECT_EQ(cal2.homing_offsets_mm, Eigen::Vector3d(-14.0, -13.5, -14.25));
  EXPECT_EQ(cal2.burr_radius_mm, 3.25);
  // Out-of-range radius: refused, the file unchanged.
  const auto bad = Run("calibrate burr --radius-mm 12 --calibration " + P("cal.json"));
  EXPECT_EQ(bad.code, 1);
  EXPECT_THAT(bad.err, HasSubstr("out of range"));
  EXPECT_EQ(calibration::ReadCalibrationFile(P("cal.json")).burr_radius_mm, 3.25);
}

// `atc run` homes the simulated stage (switches at -14 mm) before the first
// setpoint and refuses to enable when the switches are not where the
// calibration's homing record says.
TEST_F(CalibrateCli, RunHomesAndChecksTheHomingRecord) {
  calibration::CalibrationData cal;
  cal.created = calibration::CurrentUtcTimestamp();
  cal.homing_offsets_mm = Eigen::Vector3d(-14.0, -14.0, -11.0);
  calibration::WriteCalibrationFile(dir_ / "wrong.json", cal);
  cal.homing_offsets_mm = Eigen::Vector3d::Constant(-14.0);
  calibration::WriteCalibrationFile(dir_ / "right.json", cal);
  const std::string files =
      "\"constraints\": [\"" + fs::absolute("datasets/replay/cuboid_pocket.obj").string() +
      "\"], \"hand\": \"" + fs::absolute("datasets/replay/home.csv").string() + "\"";
  WriteFileAtomically(dir_ / "wrong_run.json", "{" + files + ", \"calibration\": \"wrong.json\"}");
  WriteFileAtomically(dir_ / "right_run.json", "{" + files + ", \"calibration\": \"right.json\"}");
  const auto wrong =
      Run("run --config " + P("wrong_run.json") + " --duration-s 0.2 --telemetry " + P("w.atctlm"));
  EXPECT_EQ(wrong.code, 1);
  EXPECT_THAT(wrong.err, HasSubstr("homing: axis z: limit switch found at -14"));
  EXPECT_THAT(wrong.err, HasSubstr("homing_offsets_mm[2] = -11"));
  EXPECT_THAT(wrong.err, ::testing::Not(HasSubstr("ticks")));  // no tick ran
  const auto right =
      Run("run --config " + P("right_run.json") + " --duration-s 0.2 --telemetry " + P("r.atctlm"));
  EXPECT_EQ(right.code, 0) << right.err;
  EXPECT_THAT(right.err, HasSubstr("homed, limit switches at [-14.000 -14.000 -14.000] mm"));
}

// Without a calibration a CAN stage has no homing record: refused before the
// CAN interface is opened (the test machine has none named so).
TEST_F(CalibrateCli, RunRefusesACanStageWithoutAHomingRecord) {
  WriteFileAtomically(dir_ / "can.json",
                      "{\"constraints\": [\"" +
                          fs::absolute("datasets/replay/cuboid_pocket.obj").string() +
                          "\"], \"motors\": \"socketcan:atcnone0\", \"tracker\": "
                          "\"igtl:127.0.0.1:1\"}");
  const auto r =
      Run("run --config " + P("can.json") + " --duration-s 0.1 --telemetry " + P("c.atctlm"));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("not enabled without a homing record"));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("atcnone0")));  // never opened
}

TEST_F(CalibrateCli, DoctorAcceptsTheTableTopRunConfig) {
  const auto r = Run("doctor --stage datasets/hw/table-top.json");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("run config datasets/hw/table-top.json: motors socketcan:can0"));
  EXPECT_THAT(r.out, HasSubstr("calibration datasets/hw/calibration/cal.json: OK"));
  EXPECT_THAT(r.out, HasSubstr("budget: OK"));
}

// The shipped example calibration is what the commands make of the shipped
// records (datasets/hw/calibration/make_example.py wrote both).
TEST_F(CalibrateCli, ShippedCalibrationIsMadeFromTheShippedRecords) {
  const std::string cal = P("cal.json");
  ASSERT_EQ(Run("calibrate pivot datasets/hw/calibration/pivot.csv --out " + cal).code, 0);
  ASSERT_EQ(
      Run("calibrate register datasets/hw/calibration/register.csv --calibration " + cal).code, 0);
  ASSERT_EQ(Run("calibrate burr --radius-mm 2.5 --calibration " + cal).code, 0);
  ASSERT_EQ(Run("calibrate homing --offsets-mm -14,-14,-14 --calibration " + cal).code, 0);
  const auto made = calibration::ReadCalibrationFile(cal);
  const auto shipped = calibration::ReadCalibrationFile("datasets/hw/calibration/cal.json");
  EXPECT_EQ(made.X_CD.rotation(), shipped.X_CD.rotation());
  EXPECT_EQ(made.X_CD.translation(), shipped.X_CD.translation());
  EXPECT_EQ(made.registration_rms_mm, shipped.registration_rms_mm);
  EXPECT_EQ(made.p_DH_D, shipped.p_DH_D);
  EXPECT_EQ(made.pivot_rms_mm, shipped.pivot_rms_mm);
  EXPECT_EQ(made.burr_radius_mm, shipped.burr_radius_mm);
  EXPECT_EQ(made.homing_offsets_mm, shipped.homing_offsets_mm);
  // And close to the generator's ground truth (make_example.py).
  EXPECT_LT((shipped.p_DH_D - Eigen::Vector3d(8.0, -25.0, 152.0)).norm(), 0.1);
}

}  // namespace
}  // namespace atc
