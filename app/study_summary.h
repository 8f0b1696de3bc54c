#pragma once
/// @file The end of `atc study`, of `atc merge` of study shards and of rank 0
/// under mpirun: the study's table on stdout and its report.

#include <string>

#include "atc/experiment/study.h"

namespace atc::app {

/// Prints the cells and orderings of `summary` on stdout and, unless
/// no_report (or when built without atc_reports), writes out_dir/study.html.
void FinishStudy(const experiment::StudySummary& summary, const std::string& out_dir,
                 bool no_report);

}  // namespace atc::app
