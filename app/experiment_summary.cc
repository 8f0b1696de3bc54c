#include "experiment_summary.h"

#include <cstdio>
#include <filesystem>
#include <map>
#include <utility>

#include "atc/datasets/reference_tables.h"

#ifdef ATC_HAVE_REPORTS
#include "atc/reports/report.h"
#endif

namespace atc::app {
namespace {

// Mean rms per (geometry, mode) of the paper's tables: from --reference when
// given, else the copies compiled into atc_datasets.
std::map<std::string, double> PaperMeans(const std::string& dir) {
  std::map<std::string, double> out;
  for (const char* geometry : {"cuboid", "half_sphere"}) {
    const datasets::ReferenceTable table =
        dir.empty() ? datasets::PaperReferenceTable(geometry)
                    : datasets::ReadReferenceTable(std::filesystem::path(dir) /
                                                   datasets::ReferenceTableFileName(geometry));
    std::map<std::string, std::pair<double, int>> acc;
    for (const auto& row : table.rows) {
      acc[row.mode].first += row.rms_mm;
      acc[row.mode].second += 1;
    }
    for (const auto& [mode, v] : acc) out[std::string(geometry) + "/" + mode] = v.first / v.second;
  }
  return out;
}

}  // namespace

void FinishExperiment(const std::vector<experiment::TrialResult>& results,
                      const std::string& out_dir, const std::string& reference_dir,
                      bool no_report) {
  // Summary: per trial, then mean rms per geometry and mode beside the paper.
  std::printf("%-12s %-5s %-4s %6s %8s %8s %8s %8s\n", "geometry", "trial", "mode", "n", "rms_mm",
              "var_mm2", "min_mm", "max_mm");
  std::map<std::string, std::pair<double, int>> means;
  for (const auto& r : results) {
    std::printf("%-12s %-5d %-4s %6zu %8.3f %8.3f %8.3f %8.3f\n", r.geometry.c_str(), r.trial,
                r.mode.c_str(), r.n, r.rms_mm, r.var_mm2, r.min_mm, r.max_mm);
    auto& m = means[r.geometry + "/" + r.mode];
    m.first += r.rms_mm;
    m.second += 1;
  }
  const auto paper = PaperMeans(reference_dir);
  std::printf("\n%-18s %10s %10s %8s\n", "geometry/mode", "ours_rms", "paper_rms", "diff");
  for (const auto& [key, v] : means) {
    const double ours = v.first / v.second;
    const auto it = paper.find(key);
    if (it != paper.end()) {
      std::printf("%-18s %10.3f %10.3f %+8.3f\n", key.c_str(), ours, it->second, ours - it->second);
    } else {
      std::printf("%-18s %10.3f %10s %8s\n", key.c_str(), ours, "-", "-");
    }
  }
#ifdef ATC_HAVE_REPORTS
  if (!no_report) {
    reports::GenerateReport(out_dir);
    std::printf("\nreport: %s/report.html\n", out_dir.c_str());
  }
#else
  (void)no_report;
#endif
  std::printf("results: %s/results.json\n", out_dir.c_str());
}

}  // namespace atc::app
