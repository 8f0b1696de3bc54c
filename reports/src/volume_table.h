#pragma once
/// @file The report's table of overcut and undercut volumes (internal).

#include <string>
#include <vector>

#include "atc/reports/tables.h"

namespace atc::reports::internal {

/// HTML section "Volumes against the plan": per geometry, one row per trial
/// with its overcut and undercut volume (mm^3, "-" where results.json has
/// none), then the mean per mode over the trials that have them. A run
/// without any volume gets one sentence saying so.
std::string PlanVolumesHtml(const std::vector<ComparisonTable>& tables);

}  // namespace atc::reports::internal
