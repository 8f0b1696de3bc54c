#pragma once
/// @file The end of `atc experiment` and `atc merge`: the per-trial table, the
/// mean rms per geometry and mode beside the paper's, and the report.

#include <string>
#include <vector>

#include "atc/experiment/experiment.h"

namespace atc::app {

/// Prints the tables on stdout and, unless no_report (or when built without
/// atc_reports), writes the report of out_dir.
/// @param reference_dir folder of reference tables; empty: the paper's, compiled in.
void FinishExperiment(const std::vector<experiment::TrialResult>& results,
                      const std::string& out_dir, const std::string& reference_dir, bool no_report);

}  // namespace atc::app
