// atc plan FILE.json --out DIR: assembles constraint and CAD meshes from a
// declarative plan (schema: datasets/README.md) and writes them with a README
// and, with the reports module, the 3D view plan.html.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "atc/common/file_io.h"
#include "atc/datasets/plan.h"
#include "atc/geometry/triangle_mesh.h"
#ifdef ATC_HAVE_REPORTS
#include "atc/reports/plan_view.h"
#endif

#include "command.h"

namespace atc::app {
namespace {

struct PlanArgs {
  std::string file;
  std::string out;
};

void RunPlan(const PlanArgs& args) {
  const datasets::Plan plan = datasets::LoadPlan(args.file);
  const std::string file_name = std::filesystem::path(args.file).filename().string();
  auto written = datasets::WritePlan(plan, args.out, file_name);
#ifdef ATC_HAVE_REPORTS
  const std::filesystem::path view = std::filesystem::path(args.out) / "plan.html";
  WriteFileAtomically(view, reports::PlanViewHtml(plan, file_name));
  written.push_back(view);
#endif
  std::printf("plan %s: %s\n", plan.name.c_str(), plan.title.c_str());
  for (const auto& m : plan.meshes) {
    const geometry::MeshStats s = geometry::AnalyzeMesh(m.mesh);
    std::printf(
        "  %-12s %7zu triangles, %zu components, %zu open edges, bbox [%.3f %.3f %.3f] .. "
        "[%.3f %.3f %.3f] mm\n",
        m.name.c_str(), s.triangles, s.components, s.boundary_edges, s.bbox_min.x(), s.bbox_min.y(),
        s.bbox_min.z(), s.bbox_max.x(), s.bbox_max.y(), s.bbox_max.z());
  }
  for (const auto& fit : plan.fits) {
    std::printf("  fit %s\n", datasets::DescribeFit(fit, ", ").c_str());
  }
  for (const auto& path : written) std::printf("wrote %s\n", path.string().c_str());
}

void Setup(CLI::App& root) {
  auto args = std::make_shared<PlanArgs>();
  CLI::App* cmd = root.add_subcommand(
      "plan",
      "Assemble constraint and CAD meshes from a declarative plan file (datasets/README.md)");
  cmd->add_option("file", args->file, "Plan file (JSON)")->required();
  cmd->add_option("--out", args->out, "Output directory (created)")->required();
  cmd->callback([args] { RunPlan(*args); });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
