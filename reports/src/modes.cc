#include "atc/reports/modes.h"

namespace atc::reports {

const ReportMode* FindReportMode(std::string_view name) {
  for (const ReportMode& m : kReportModes) {
    if (name == m.name) return &m;
  }
  return nullptr;
}

std::size_t ReportModeOrder(std::string_view name) {
  const ReportMode* m = FindReportMode(name);
  return m == nullptr ? kReportModes.size() : static_cast<std::size_t>(m - kReportModes.data());
}

const char* ReportModeColour(std::string_view name) {
  const ReportMode* m = FindReportMode(name);
  return m == nullptr ? "#777777" : m->colour;
}

std::vector<std::string> ReportModeNames() {
  std::vector<std::string> names;
  for (const ReportMode& m : kReportModes) names.emplace_back(m.name);
  return names;
}

std::string ReportModeList() {
  std::string list;
  for (const ReportMode& m : kReportModes) list += (list.empty() ? "" : ", ") + std::string(m.name);
  return list;
}

}  // namespace atc::reports
