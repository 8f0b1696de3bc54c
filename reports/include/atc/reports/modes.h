#pragma once
/// @file
/// The control modes the reports know, in one place: their names as
/// results.json spells them, their order in every table and figure, and their
/// colours. First the paper's three in its order (Sec. 2.8.1, Tables 1 and 2),
/// then the semi-automatic mode of its outlook (Sec. 4), which the paper never
/// measured: it has no paper values, and a run without it reports exactly as
/// before it was known. The names and their order are control::kModeNames'
/// (control/modes.h), checked at compile time in modes.cc.

#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace atc::reports {

/// One control mode as the reports show it.
struct ReportMode {
  const char* name{""};    ///< results.json's trial "mode", e.g. "EM".
  const char* colour{""};  ///< Boxes, plots and table cells (ColorBrewer Dark2).
  bool in_paper{false};    ///< The paper has values of it (Tables 1 and 2, Figs. 11 to 13).
};

/// PCM (power-controlled), EM (evasive), SM (smoothing), SAM (semi-automatic).
inline constexpr std::array<ReportMode, 4> kReportModes{{
    {"PCM", "#d95f02", true},
    {"EM", "#1b9e77", true},
    {"SM", "#7570b3", true},
    {"SAM", "#e7298a", false},
}};

/// The mode called `name` (exact spelling), nullptr for any other text.
const ReportMode* FindReportMode(std::string_view name);

/// Position of `name` in kReportModes; kReportModes.size() for an unknown name,
/// which so sorts after every known mode.
std::size_t ReportModeOrder(std::string_view name);

/// The mode's colour; a neutral grey for an unknown name.
const char* ReportModeColour(std::string_view name);

/// The names in kReportModes order, e.g. for a CLI choice.
std::vector<std::string> ReportModeNames();

/// "PCM, EM, SM, SAM", for messages and help texts.
std::string ReportModeList();

}  // namespace atc::reports
