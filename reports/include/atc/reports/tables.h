#pragma once
/// @file
/// Tables 1 and 2 of a run beside the paper's, as Markdown, CSV and LaTeX
/// (booktabs); a geometry the paper has no table of gets the run's columns only.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "atc/datasets/reference_tables.h"
#include "atc/reports/results.h"

namespace atc::reports {

/// One (trial, mode) row: the run's values and the paper's, either may be missing.
struct ComparisonRow {
  int trial{0};
  std::string mode{};
  std::optional<TrialResult> run{};
  std::optional<datasets::ReferenceRow> paper{};
};

/// The comparison table of one geometry.
struct ComparisonTable {
  std::string geometry{};  ///< "cuboid", "half_sphere" or another of the run's.
  std::string caption{};   ///< e.g. "Table 1: deviations to the regression plane (cuboid)".
  std::vector<ComparisonRow> rows{};
};

/// "Table 1" for "cuboid", "Table 2" for "half_sphere", "" for a geometry the
/// paper has no table of.
std::string PaperTableName(std::string_view geometry);

/// The heading of the paper's columns: "Paper, Table 1", or "Paper (no table
/// for this geometry)".
std::string PaperColumnsHeading(std::string_view geometry);

/// Rows for every (trial, mode) in the run or the reference, ordered by trial,
/// then mode as kReportModes (PCM, EM, SM, SAM). The reference has no SAM: a
/// SAM row has the run's values only (its paper cells are "-").
ComparisonTable BuildComparison(const RunResults& run, std::string_view geometry,
                                const datasets::ReferenceTable& reference);

/// GitHub Markdown: one table per geometry with a header naming the column convention.
std::string TablesMarkdown(const std::vector<ComparisonTable>& tables);

/// One CSV: geometry,trial,mode,n,rms_mm,var_mm2,min_mm,max_mm,mean_mm,pv_minzone_mm,
/// milling_time_s,paper_n,paper_rms_mm,paper_var_mm2,paper_min_mm,paper_max_mm;
/// empty fields where a value is missing.
std::string TablesCsv(const std::vector<ComparisonTable>& tables);

/// The osteotomy's cut faces against the plan (TrialResult::cut_planes,
/// paper Sec. 2.8.2) as GitHub Markdown: per geometry whose trials have
/// them, one row per (trial, mode, plane): n, flatness (RMS and PV of the
/// residuals), signed position error and angle error. "" when no trial has
/// cut planes (the paper's tables.md is unchanged).
std::string CutPlanesMarkdown(const std::vector<ComparisonTable>& tables);
/// The same as CSV: geometry,trial,mode,plane,n,rms_mm,pv_mm,position_error_mm,
/// angle_error_deg; "" when no trial has cut planes.
std::string CutPlanesCsv(const std::vector<ComparisonTable>& tables);

/// The same as LaTeX with booktabs (one table environment per geometry,
/// \label{tab:atc-<geometry>-cut-planes}); "" when no trial has cut planes.
std::string CutPlanesLatex(const std::vector<ComparisonTable>& tables);

/// LaTeX with booktabs (\toprule, \midrule, \cmidrule, \bottomrule): one table
/// environment per geometry; needs \usepackage{booktabs}.
std::string TablesLatex(const std::vector<ComparisonTable>& tables);

}  // namespace atc::reports
