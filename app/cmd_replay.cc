// atc replay: offline replay of a home-position trajectory through the
// behaviour controller (issue contract: flags and CSV columns below are stable).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "atc/common/csv.h"
#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/control/position_controller.h"
#include "atc/geometry/collision_world.h"
#include "atc/geometry/triangle_mesh.h"
#include "atc/pipeline/home_trajectory.h"

#include "command.h"

namespace atc::app {
namespace {

struct ReplayArgs {
  std::vector<std::string> constraints;
  double radius_mm = 0;
  std::string input, output;
};

// FILE or FILE@tx,ty,tz[,rx,ry,rz]: translation in mm, rotation vector in degrees.
geometry::TriangleMesh LoadPlacedMesh(const std::string& spec, std::size_t* dropped) {
  const auto at = spec.rfind('@');
  const std::string file = at == std::string::npos ? spec : spec.substr(0, at);
  auto loaded = geometry::LoadMesh(file);
  *dropped += loaded.report.degenerate_dropped;
  if (at != std::string::npos) {
    std::vector<double> v;
    std::stringstream ss(spec.substr(at + 1));
    std::string item;
    while (std::getline(ss, item, ',')) {
      try {
        std::size_t used = 0;
        v.push_back(std::stod(item, &used));
        // stod also reads "inf" and "nan", which would place the mesh nowhere.
        ATC_THROW_UNLESS(used == item.size() && std::isfinite(v.back()), "");
      } catch (const std::exception&) {
        ATC_THROW_UNLESS(false,
                         "--constraint " << spec << ": '" << item << "' is not a finite number");
      }
    }
    ATC_THROW_UNLESS(
        v.size() == 3 || v.size() == 6,
        "--constraint " << spec << ": expected @tx,ty,tz or @tx,ty,tz,rx,ry,rz (mm, deg)");
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    if (v.size() == 6) {
      const Eigen::Vector3d rv = Eigen::Vector3d(v[3], v[4], v[5]) * M_PI / 180.0;
      if (rv.norm() > 0) R = Eigen::AngleAxisd(rv.norm(), rv.normalized()).toRotationMatrix();
    }
    loaded.mesh.Transform(geometry::RigidTransform(R, Eigen::Vector3d(v[0], v[1], v[2])));
  }
  return loaded.mesh;
}

void RunReplay(const ReplayArgs& args) {
  geometry::TriangleMesh all;
  std::size_t dropped = 0;
  for (const auto& spec : args.constraints) all.Append(LoadPlacedMesh(spec, &dropped));
  const geometry::CollisionWorld world(all);
  control::PositionControllerOptions options;
  options.radius_mm = args.radius_mm;
  control::PositionController controller(&world, options);

  const pipeline::HomeTrajectory input = pipeline::ReadHomeTrajectory(args.input);

  std::string out =
      "t_s,home_x_mm,home_y_mm,home_z_mm,target_x_mm,target_y_mm,target_z_mm,status,"
      "phases,contacts\n";
  out.reserve(out.size() + input.size() * 120);
  std::vector<double> iteration_us;
  iteration_us.reserve(input.size());
  int counts[5] = {};
  char line[512];
  for (std::size_t i = 0; i < input.size(); ++i) {
    const Eigen::Vector3d& home = input.home_K_mm[i];
    const auto t0 = std::chrono::steady_clock::now();
    const control::ControlOutput& o = controller.Step(home);
    const auto t1 = std::chrono::steady_clock::now();
    iteration_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    ++counts[static_cast<int>(o.status)];
    std::snprintf(line, sizeof(line), "%s,%s,%s,%s,%s,%s,%s,%s,%d,%d\n",
                  FormatDouble(input.t_s[i]).c_str(), FormatDouble(home.x()).c_str(),
                  FormatDouble(home.y()).c_str(), FormatDouble(home.z()).c_str(),
                  FormatDouble(o.target.x()).c_str(), FormatDouble(o.target.y()).c_str(),
                  FormatDouble(o.target.z()).c_str(), control::ToString(o.status), o.phases,
                  o.num_normals);
    out += line;
  }
  WriteFileAtomically(args.output, out);
  std::sort(iteration_us.begin(), iteration_us.end());
  auto pct = [&](double q) {
    return iteration_us[std::min(iteration_us.size() - 1,
                                 static_cast<std::size_t>(q * (iteration_us.size() - 1)))];
  };
  std::printf(
      "replay: %zu iterations on %zu triangles (%zu degenerate dropped), radius %.3f mm\n"
      "status: free %d, contact %d, stuck %d, penetrating %d, invalid %d\n"
      "iteration time: median %.2f us, p99 %.2f us, max %.2f us\n"
      "wrote %s\n",
      input.size(), world.num_triangles(), dropped, args.radius_mm, counts[0], counts[1], counts[2],
      counts[3], counts[4], pct(0.5), pct(0.99), iteration_us.back(), args.output.c_str());
}

void Setup(CLI::App& root) {
  auto args = std::make_shared<ReplayArgs>();
  CLI::App* cmd = root.add_subcommand(
      "replay", "Replay a home-position trajectory through the behaviour controller");
  cmd->add_option("--constraint", args->constraints,
                  "Constraint mesh (STL/OBJ/OFF/PLY, mm); repeatable. FILE@tx,ty,tz[,rx,ry,rz] "
                  "places it (mm; rotation vector in degrees)")
      ->required();
  cmd->add_option("--radius-mm", args->radius_mm, "Burr radius in mm")
      ->required()
      ->check(CLI::Range(1e-3, 100.0));
  cmd->add_option("--input", args->input,
                  "CSV with header t_s,x_mm,y_mm,z_mm (home position in "
                  "the constraint frame)")
      ->required();
  cmd->add_option("--output", args->output,
                  "Output CSV: t_s,home_*_mm,target_*_mm,status,phases,contacts")
      ->required();
  cmd->callback([args] { RunReplay(*args); });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
