#include "volume_table.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <optional>
#include <sstream>

#include "atc/reports/modes.h"

#include "encoding.h"

namespace atc::reports::internal {
namespace {

std::string Volume(const std::optional<double>& v) {
  if (!v) return "&ndash;";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", *v);
  return buf;
}

bool HasVolumes(const TrialResult& t) {
  return t.overcut_volume_mm3.has_value() || t.undercut_volume_mm3.has_value();
}

// Mean per mode of each volume over the trials that record it.
std::string ModeMeans(const ComparisonTable& t) {
  struct Acc {
    double over{0}, under{0};
    int n_over{0}, n_under{0};
  };
  std::map<std::string, Acc> by_mode;
  for (const auto& r : t.rows) {
    if (!r.run) continue;
    Acc& a = by_mode[r.mode];
    if (r.run->overcut_volume_mm3) {
      a.over += *r.run->overcut_volume_mm3;
      ++a.n_over;
    }
    if (r.run->undercut_volume_mm3) {
      a.under += *r.run->undercut_volume_mm3;
      ++a.n_under;
    }
  }
  std::ostringstream h;
  h << "<table class=\"summary\"><caption>Mean volumes per mode (" << HtmlEscape(t.geometry)
    << ")</caption><thead><tr><th>Mode</th><th>trials</th><th>mean overcut [mm&sup3;]</th>"
    << "<th>mean undercut [mm&sup3;]</th></tr></thead><tbody>\n";
  for (const ReportMode& m : kReportModes) {
    const char* mode = m.name;
    const auto it = by_mode.find(mode);
    if (it == by_mode.end()) continue;
    const Acc& a = it->second;
    const auto mean = [](double sum, int n) {
      return n == 0 ? std::optional<double>() : std::optional<double>(sum / n);
    };
    h << "<tr><td class=\"mode " << mode << "\">" << mode << "</td><td>"
      << std::max(a.n_over, a.n_under) << "</td><td>" << Volume(mean(a.over, a.n_over))
      << "</td><td>" << Volume(mean(a.under, a.n_under)) << "</td></tr>\n";
  }
  h << "</tbody></table>\n";
  return h.str();
}

}  // namespace

std::string PlanVolumesHtml(const std::vector<ComparisonTable>& tables) {
  std::ostringstream h;
  h << "<h2 id=\"volumes\">Volumes against the plan</h2>\n"
    << "<p class=\"note\">Overcut: material removed inside the planned remaining material "
       "(beyond the plan). Undercut: planned removal left standing. Both in mm&sup3;, "
       "integrated over the milled block (the simulated runner: exactly along every dexel "
       "column; a scan study: over the row's scanned surface mesh against the plan surface, "
       "as atc eval volume). &ndash;: not recorded (a scan without a mesh).</p>\n";
  bool any = false;
  for (const auto& t : tables) {
    for (const auto& r : t.rows) any = any || (r.run && HasVolumes(*r.run));
  }
  if (!any) {
    h << "<p>Not recorded in results.json (a run without volumes, or scans without a "
         "surface mesh).</p>\n";
    return h.str();
  }
  for (const auto& t : tables) {
    // A geometry without trials (a study of cuboids only) gets no empty table.
    if (std::none_of(t.rows.begin(), t.rows.end(), [](const auto& r) { return r.run.has_value(); }))
      continue;
    h << "<table class=\"volumes\"><caption>Volumes (" << HtmlEscape(t.geometry)
      << ")</caption><thead><tr><th>Trial</th><th>Mode</th><th>overcut [mm&sup3;]</th>"
      << "<th>undercut [mm&sup3;]</th></tr></thead><tbody>\n";
    for (const auto& r : t.rows) {
      if (!r.run) continue;
      h << "<tr><td>" << r.trial << "</td><td class=\"mode " << r.mode << "\">" << r.mode
        << "</td><td>" << Volume(r.run->overcut_volume_mm3) << "</td><td>"
        << Volume(r.run->undercut_volume_mm3) << "</td></tr>\n";
    }
    h << "</tbody></table>\n" << ModeMeans(t);
  }
  return h.str();
}

}  // namespace atc::reports::internal
