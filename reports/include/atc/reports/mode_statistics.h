#pragma once
/// @file
/// Statistics of a run across its trials (for a study: users x trials), per
/// geometry and mode, and paired comparisons between the modes
/// (eval/statistics.h): the tables statistics.{md,csv,tex} and a section of
/// report.html.
///
/// Units of observation: one trial of results.json, i.e. one milled block.
/// A comparison of modes A and B pairs the trials of one geometry with the
/// same trial number, which is the same simulated operator realisation in a
/// simulated run and the same (user, user's trial) in `atc eval study`; a
/// trial present in only one of the two modes is left out of that pair.
/// Differences are A - B, so a negative mean difference of delta_rms says A
/// milled closer to its reference than B.

#include <filesystem>
#include <string>
#include <vector>

#include "atc/eval/statistics.h"
#include "atc/reports/results.h"

namespace atc::reports {

/// One metric of one mode: mean, sample SD and 95 % interval over trials.
struct ModeSummaryRow {
  std::string geometry{};
  std::string metric{};  ///< "rms_mm", "min_mm" or "max_mm".
  std::string mode{};
  eval::SampleSummary summary{};
};

/// One metric of two modes, paired over trials.
struct ModePairRow {
  std::string geometry{};
  std::string metric{};
  std::string mode_a{};
  std::string mode_b{};
  eval::PairedComparison comparison{};
};

struct ModeStatistics {
  std::vector<ModeSummaryRow> summaries{};
  std::vector<ModePairRow> pairs{};
};

/// Summaries of every (geometry, metric, mode) with trials and comparisons of
/// every pair of modes with at least one common trial, both in kReportModes
/// order (PCM-EM, PCM-SM, EM-SM; with SAM trials also PCM-SAM, EM-SAM, SM-SAM,
/// each after its first mode's other pairs).
ModeStatistics ComputeModeStatistics(const RunResults& run);

/// GitHub Markdown: a summary table and a comparison table per geometry.
std::string ModeStatisticsMarkdown(const ModeStatistics& s);
/// One CSV: kind,geometry,metric,mode,mode_b,n,mean,sd,ci95_low,ci95_high,
/// mean_difference,t,t_p_value,wilcoxon_w,wilcoxon_p_value; kind is
/// "summary" or "paired", fields that do not apply or are undefined (NaN,
/// e.g. the SD of one trial) are empty.
std::string ModeStatisticsCsv(const ModeStatistics& s);
/// LaTeX, booktabs, one table environment (label tab:atc-mode-statistics).
std::string ModeStatisticsLatex(const ModeStatistics& s);
/// Writes dir/statistics.{md,csv,tex} atomically and appends their paths.
void WriteModeStatisticsFiles(const std::filesystem::path& dir, const ModeStatistics& s,
                              std::vector<std::filesystem::path>* written);
/// The report.html section (heading id "statistics").
std::string ModeStatisticsHtml(const ModeStatistics& s);

}  // namespace atc::reports
