#pragma once
/// @file
/// The report of a study (`atc study`, or `atc report DIR` of a study
/// directory): DIR/study.html, one self-contained page (inline SVG and CSS, no
/// network) from DIR/study.json (contract in README.md):
///  - per geometry and mode the mean delta_rms over the replicates with its
///    SD and 95 % interval beside the paper's mean and interval over its three
///    trials, and the fraction of replicates within 0.05 mm of the paper;
///  - a forest plot of those intervals, ours above the paper's, per geometry;
///  - the ordering PCM > EM > SM: the fraction of replicates that keep it and
///    the paired test of each step;
///  - per trial (per user) the spread over the replicates beside the paper's row.

#include <filesystem>
#include <string>

namespace atc::reports {

/// The forest plot of a study.json document (its text) as an SVG element.
/// @throws atc::Error naming `source_name` and the field when it is malformed.
std::string StudyForestPlotSvg(const std::string& study_json, const std::string& source_name);

/// Writes DIR/study.html atomically and returns its path.
/// @throws atc::Error naming DIR/study.json and the field when it is missing
/// or malformed.
std::filesystem::path WriteStudyReport(const std::filesystem::path& dir);

}  // namespace atc::reports
