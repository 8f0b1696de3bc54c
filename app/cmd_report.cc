// atc report DIR: the HTML report, paper tables and figures of a run
// (DIR/results.json; contract in reports/README.md).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "atc/reports/report.h"
#include "atc/reports/study_report.h"

#include "command.h"

namespace atc::app {
namespace {

struct ReportArgs {
  std::string dir;
  std::string reference;
  std::string gnuplot;
};

void RunReport(const ReportArgs& args) {
  // A study directory (atc study) has study.json and no results.json of its own.
  if (std::filesystem::exists(std::filesystem::path(args.dir) / "study.json") &&
      !std::filesystem::exists(std::filesystem::path(args.dir) / "results.json")) {
    std::printf("wrote %s\n", reports::WriteStudyReport(args.dir).string().c_str());
    return;
  }
  reports::ReportOptions options;
  options.reference_dir = args.reference;
  options.gnuplot = args.gnuplot;
  const reports::ReportSummary summary = reports::GenerateReport(args.dir, options);
  for (const auto& w : summary.warnings) std::fprintf(stderr, "atc: warning: %s\n", w.c_str());
  std::printf("report: %zu files written, %zu warnings (listed in report.html)\n",
              summary.files.size(), summary.warnings.size());
  for (const auto& f : summary.files) std::printf("wrote %s\n", f.string().c_str());
}

void Setup(CLI::App& root) {
  auto args = std::make_shared<ReportArgs>();
  CLI::App* cmd = root.add_subcommand(
      "report",
      "Write report.html, tables.{md,csv,tex} and figures/ for the run in DIR (reads "
      "DIR/results.json; see reports/README.md)");
  cmd->add_option("dir", args->dir, "Run directory holding results.json")->required();
  cmd->add_option("--reference", args->reference,
                  "Folder with table1_cuboid.csv and table2_half_sphere.csv (default: the "
                  "paper's tables compiled in from datasets/reference/)");
  cmd->add_option("--gnuplot", args->gnuplot, "gnuplot executable (default: gnuplot on PATH)");
  cmd->callback([args] { RunReport(*args); });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
