// `atc eval study`: the scans of a real experiment, listed in a manifest, as
// the simulated experiment's results.json, tables and report
// (experiment/scan_study.h, docs/eval-mesh.md).
//
//   atc eval study MANIFEST.csv --out DIR [--floor-margin-mm M]
//       [--half-sphere-max-polar-deg A] [--max-distance-mm D] [--unit mm|m]
//       [--no-report] [--gnuplot PATH]
//   atc eval study --write-example DIR [--users N] [--trials N] [--points N] [--seed S]
//
// A manifest may add a `scan_mesh` column: the volumes against the plan of
// each row's scanned surface mesh (scan_study.h).
#include "cmd_eval_study.h"

#include <cstdio>
#include <memory>
#include <string>

#include "atc/common/error.h"
#include "atc/experiment/scan_study.h"
#ifdef ATC_HAVE_REPORTS
#include "atc/reports/report.h"
#endif

namespace atc::app {
namespace {

struct StudyArgs {
  std::string manifest;
  std::string out_dir;
  std::string example_dir;
  experiment::ScanStudyOptions options;
  experiment::ExampleStudyOptions example;
  bool no_report{false};
  std::string gnuplot;
};

void Run(const StudyArgs& a) {
  if (!a.example_dir.empty()) {
    if (!a.manifest.empty()) throw CLI::ValidationError("--write-example takes no MANIFEST.csv");
    experiment::WriteExampleStudy(a.example_dir, a.example);
    std::printf("wrote %s/manifest.csv and its clouds\n", a.example_dir.c_str());
    return;
  }
  // Usage errors (exit 2), as CLI11's own.
  if (a.manifest.empty()) throw CLI::RequiredError("MANIFEST.csv (or --write-example DIR)");
  if (a.out_dir.empty()) throw CLI::RequiredError("--out");
  const int n = experiment::RunScanStudy(a.manifest, a.out_dir, a.options);
  std::printf("study: %d trials evaluated, wrote %s/results.json\n", n, a.out_dir.c_str());
  if (a.no_report) return;
#ifndef ATC_HAVE_REPORTS
  ATC_THROW_UNLESS(false, "this atc was built without atc_reports: run with --no-report");
#else
  reports::ReportOptions ro;
  ro.gnuplot = a.gnuplot;
  const reports::ReportSummary summary = reports::GenerateReport(a.out_dir, ro);
  for (const auto& w : summary.warnings) std::fprintf(stderr, "atc: warning: %s\n", w.c_str());
  std::printf("report: %zu files written, %zu warnings (listed in report.html)\n",
              summary.files.size(), summary.warnings.size());
#endif
}

}  // namespace

void AddEvalStudyCommand(CLI::App& eval) {
  auto a = std::make_shared<StudyArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "study",
      "Scans of a real experiment (manifest user,mode,geometry,trial,cloud,fiducials) to "
      "results.json, Tables 1 and 2 and report.html");
  cmd->add_option("manifest", a->manifest, "Manifest CSV (paths relative to its folder)");
  cmd->add_option("--out", a->out_dir, "Output folder (results.json, trials/, report)");
  cmd->add_option("--floor-margin-mm", a->options.floor_margin_mm,
                  "Cuboid: floor points kept this far from the walls")
      ->capture_default_str();
  cmd->add_option("--half-sphere-max-polar-deg", a->options.half_sphere_max_polar_deg,
                  "Half sphere: bowl points kept up to this polar angle")
      ->capture_default_str();
  cmd->add_option("--max-distance-mm", a->options.max_distance_mm,
                  "Points (and scan mesh triangles) farther from the nominal are not part of it")
      ->capture_default_str();
  cmd->add_option("--unit", a->options.unit, "Unit of the cloud and scan mesh coordinates")
      ->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();
  cmd->add_flag("--no-report", a->no_report, "Write results.json and trials/ only");
  cmd->add_option("--gnuplot", a->gnuplot, "gnuplot executable (default: gnuplot on PATH)");
  cmd->add_option("--write-example", a->example_dir,
                  "Write the synthetic example study (manifest.csv, clouds/) into this folder");
  cmd->add_option("--users", a->example.users, "Example: users")->capture_default_str();
  cmd->add_option("--trials", a->example.trials, "Example: trials per user")->capture_default_str();
  cmd->add_option("--points", a->example.points, "Example: points per cloud on the patch")
      ->capture_default_str();
  cmd->add_option("--seed", a->example.seed, "Example: seed")->capture_default_str();
  cmd->callback([a] { Run(*a); });
}

}  // namespace atc::app
