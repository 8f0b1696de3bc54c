#pragma once
/// @file The report's section on the osteotomy's cut planes (internal).

#include <string>
#include <vector>

#include "atc/reports/tables.h"

namespace atc::reports::internal {

/// HTML section "Cut planes against the plan" (paper Sec. 2.8.2): per
/// geometry whose trials have cut planes (TrialResult::cut_planes), one row
/// per trial, mode and plane (n, RMS and PV of the residuals, signed position
/// error, angle error), then the mean per mode and plane. "" when no trial
/// has cut planes, so the paper's report is unchanged.
std::string CutPlanesHtml(const std::vector<ComparisonTable>& tables);

}  // namespace atc::reports::internal
