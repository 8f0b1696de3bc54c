#include "cut_plane_table.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <sstream>
#include <utility>

#include "atc/reports/modes.h"

#include "encoding.h"

namespace atc::reports::internal {
namespace {

std::string Fixed3(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", v);
  return buf;
}

// Mean per (mode, plane) of each column over the trials.
std::string ModeMeans(const ComparisonTable& t) {
  struct Acc {
    double rms{0}, pv{0}, position{0}, angle{0};
    int n{0};
  };
  std::map<std::pair<std::string, std::string>, Acc> acc;
  std::vector<std::string> planes;
  for (const auto& r : t.rows) {
    if (!r.run) continue;
    for (const TrialCutPlane& c : r.run->cut_planes) {
      if (std::find(planes.begin(), planes.end(), c.name) == planes.end()) {
        planes.push_back(c.name);
      }
      Acc& a = acc[{r.mode, c.name}];
      a.rms += c.rms_mm;
      a.pv += c.pv_mm;
      a.position += c.position_error_mm;
      a.angle += c.angle_error_deg;
      ++a.n;
    }
  }
  std::ostringstream h;
  h << "<table class=\"summary\"><caption>Mean per mode and plane (" << HtmlEscape(t.geometry)
    << ")</caption><thead><tr><th>Mode</th><th>plane</th><th>trials</th><th>rms [mm]</th>"
    << "<th>PV [mm]</th><th>position error [mm]</th><th>angle error [&deg;]</th></tr></thead>"
    << "<tbody>\n";
  for (const ReportMode& m : kReportModes) {
    const char* mode = m.name;
    for (const std::string& plane : planes) {
      const auto it = acc.find({mode, plane});
      if (it == acc.end()) continue;
      const Acc& a = it->second;
      h << "<tr><td class=\"mode " << mode << "\">" << mode << "</td><td>" << HtmlEscape(plane)
        << "</td><td>" << a.n << "</td><td>" << Fixed3(a.rms / a.n) << "</td><td>"
        << Fixed3(a.pv / a.n) << "</td><td>" << Fixed3(a.position / a.n) << "</td><td>"
        << Fixed3(a.angle / a.n) << "</td></tr>\n";
    }
  }
  h << "</tbody></table>\n";
  return h.str();
}

}  // namespace

std::string CutPlanesHtml(const std::vector<ComparisonTable>& tables) {
  const auto has = [](const ComparisonTable& t) {
    return std::any_of(t.rows.begin(), t.rows.end(),
                       [](const ComparisonRow& r) { return r.run && !r.run->cut_planes.empty(); });
  };
  if (std::none_of(tables.begin(), tables.end(), has)) return {};
  std::ostringstream h;
  h << "<h2 id=\"cut_planes\">Cut planes against the plan (osteotomy, Sec. 2.8.2)</h2>\n"
    << "<p class=\"note\">Each milled cut face is digitized inside the bone section and fitted "
       "with a plane. Flatness: RMS and peak-to-valley of the residuals from that plane. "
       "Position error: signed distance of the fitted plane from the planned one at the planned "
       "centre, along the planned normal (&gt; 0: material left in front of the plane, &lt; 0: "
       "cut into the protected bone). Angle error: between the fitted and the planned normal. "
       "Also in tables.md and cut_planes.csv.</p>\n";
  for (const auto& t : tables) {
    if (!has(t)) continue;
    h << "<table class=\"cut_planes\"><caption>Cut planes (" << HtmlEscape(t.geometry)
      << ")</caption><thead><tr><th>Trial</th><th>Mode</th><th>plane</th><th>n</th>"
      << "<th>rms [mm]</th><th>PV [mm]</th><th>position error [mm]</th>"
      << "<th>angle error [&deg;]</th></tr></thead><tbody>\n";
    for (const auto& r : t.rows) {
      if (!r.run) continue;
      for (const TrialCutPlane& c : r.run->cut_planes) {
        h << "<tr><td>" << r.trial << "</td><td class=\"mode " << r.mode << "\">" << r.mode
          << "</td><td>" << HtmlEscape(c.name) << "</td><td>" << c.n << "</td><td>"
          << Fixed3(c.rms_mm) << "</td><td>" << Fixed3(c.pv_mm) << "</td><td>"
          << Fixed3(c.position_error_mm) << "</td><td>" << Fixed3(c.angle_error_deg)
          << "</td></tr>\n";
      }
    }
    h << "</tbody></table>\n" << ModeMeans(t);
  }
  return h.str();
}

}  // namespace atc::reports::internal
