#include "atc/reports/modes.h"

#include "atc/control/modes.h"

namespace atc::reports {
namespace {

// The reports know every control mode, by its name, in its order.
constexpr bool SameAsTheControlModes() {
  if (kReportModes.size() != control::kModeNames.size()) return false;
  for (std::size_t i = 0; i < kReportModes.size(); ++i) {
    if (std::string_view(kReportModes[i].name) != control::kModeNames[i]) return false;
  }
  return true;
}
static_assert(SameAsTheControlModes(),
              "kReportModes must list control::kModeNames (core/control/modes.h), in order");

}  // namespace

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
