#include "atc/reports/report.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <system_error>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/common/version.h"
#include "atc/datasets/reference_tables.h"
#include "atc/geometry/triangle_mesh.h"
#include "atc/reports/deviations.h"
#include "atc/reports/gnuplot.h"
#include "atc/reports/map_consistency.h"
#include "atc/reports/mode_statistics.h"
#include "atc/reports/modes.h"
#include "atc/reports/results.h"
#include "atc/reports/tables.h"

#include "cut_plane_table.h"
#include "encoding.h"
#include "figures.h"
#include "surface_view.h"
#include "volume_table.h"
#include <stdlib.h>

namespace atc::reports {
namespace {

namespace fs = std::filesystem;
using internal::HtmlEscape;

// The paper's geometries: always laid out (the report puts the run beside the
// paper's Tables 1 and 2); any other geometry of the run follows them.
constexpr const char* kPaperGeometries[] = {"cuboid", "half_sphere"};

// A private scratch folder for gnuplot, removed on every exit path.
class ScratchDir {
 public:
  ScratchDir() {
    std::string pattern = (fs::temp_directory_path() / "atc-report-XXXXXX").string();
    ATC_THROW_UNLESS(::mkdtemp(pattern.data()) != nullptr,
                     "cannot create a temporary folder in " << fs::temp_directory_path().string());
    path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

struct FileStatus {
  std::string label;  // "deviations_csv"
  std::string given;  // Path as in results.json ("" = not given).
  std::string state;  // "not given", "missing", "ok", "unreadable"
  std::string detail;
};

struct TrialData {
  const TrialResult* trial = nullptr;
  std::vector<double> deviations;  // Empty when not available.
  std::optional<DeviationStats> recomputed;
  std::string consistency;  // "", "consistent" or what differs.
  std::optional<DeviationMap> map;
  std::string map_note;
  std::vector<FileStatus> files;
};

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  std::string s = buf;
  if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-') s.erase(0, 1);
  return s;
}

std::string Label(const TrialResult& t) {
  return t.geometry + " trial " + std::to_string(t.trial) + " " + t.mode;
}

// "half_sphere" -> "half sphere"; a geometry name (IsGeometryName) needs no
// other escaping in HTML, file names or gnuplot titles.
std::string Pretty(std::string_view geometry) {
  std::string out(geometry);
  std::replace(out.begin(), out.end(), '_', ' ');
  return out;
}

// What the run holds, for the page's first line: the paper's foam block
// tests (Sec. 2.8.1), the femoral neck osteotomy (Sec. 2.8.2), other geometries
// by name; in the order of the run's trials.
std::string RunScopeHtml(const RunResults& run) {
  std::vector<std::string> parts;
  const auto add = [&](const std::string& part) {
    if (std::find(parts.begin(), parts.end(), part) == parts.end()) parts.push_back(part);
  };
  for (const TrialResult& t : run.trials) {
    if (!PaperTableName(t.geometry).empty()) {
      add("Foam block tests of the paper (Sec. 2.8.1, Tables 1 and 2, Figs. 11 to 13)");
    } else if (t.geometry == "osteotomy") {
      add("the femoral neck osteotomy (Sec. 2.8.2: the cut planes against the plan)");
    } else {
      add("the " + Pretty(t.geometry) + " trials");
    }
  }
  if (parts.empty()) return "No trials";
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    out += i == 0 ? "" : (i + 1 == parts.size() ? " and " : ", ");
    out += parts[i];
  }
  out[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(out[0])));
  return out;
}

// The paper's figure numbers for its two geometries, a generic name otherwise
// ("boxplot_<geometry>" cannot collide with the paper's "fig12_"/"fig13_").
std::string BoxplotStem(std::string_view geometry) {
  if (geometry == "cuboid") return "fig12_cuboid_boxplot";
  if (geometry == "half_sphere") return "fig13_half_sphere_boxplot";
  return "boxplot_" + std::string(geometry);
}

std::string MapStem(std::string_view geometry) {
  return "fig11_" + std::string(geometry) + "_deviation_maps";
}

fs::path Resolve(const fs::path& dir, const std::string& given) {
  const fs::path p(given);
  return p.is_absolute() ? p : dir / p;
}

// The maps' full range and the share of cells beyond the colour scale
// (drawn in its end colours), so that a saturated scale is stated.
std::string MapRangeNote(const std::vector<const DeviationMap*>& maps, double limit) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  std::size_t cells = 0, beyond = 0;
  for (const DeviationMap* m : maps) {
    for (double d : m->d_mm) {
      if (!std::isfinite(d)) continue;
      lo = std::min(lo, d);
      hi = std::max(hi, d);
      ++cells;
      beyond += std::abs(d) > limit;
    }
  }
  if (cells == 0) return "";
  return "; the maps span " + Fixed(lo, 2) + " to " + Fixed(hi, 2) + " mm, " +
         std::to_string(beyond) + " of " + std::to_string(cells) + " cells (" +
         Fixed(100.0 * static_cast<double>(beyond) / static_cast<double>(cells), 1) +
         " %) lie beyond the scale and show its end colours";
}

// A half sphere's fitted centre from its model ({"center_mm": [x, y, z]} or
// "centre_mm"), if it has one.
std::optional<std::array<double, 3>> SphereCentre(const TrialResult& t) {
  if (t.geometry != "half_sphere" || t.model_json.empty()) return std::nullopt;
  const nlohmann::json m = nlohmann::json::parse(t.model_json, nullptr, false);
  for (const char* key : {"center_mm", "centre_mm"}) {
    if (!m.is_object() || !m.contains(key)) continue;
    const nlohmann::json& c = m.at(key);
    if (c.is_array() && c.size() == 3 && c[0].is_number() && c[1].is_number() && c[2].is_number()) {
      return std::array<double, 3>{c[0].get<double>(), c[1].get<double>(), c[2].get<double>()};
    }
  }
  return std::nullopt;
}

// The map against the trial's digitized points (map_consistency.h): the
// result goes into the map's file status, a disagreement into the warnings.
void CheckMap(const fs::path& dir, const TrialResult& t, TrialData* data, FileStatus* map,
              std::vector<std::string>* warnings) {
  std::optional<MapPointConsistency> c;
  try {
    c = CheckMapAgainstDeviationsFile(*data->map, Resolve(dir, t.files.deviations_csv), 1.0,
                                      SphereCentre(t));
  } catch (const std::exception& e) {
    warnings->push_back(Label(t) + ": map check: " + e.what());
    return;
  }
  if (!c) return;  // No x_mm, y_mm columns: nothing to compare.
  const std::string what = std::to_string(c->compared) + " of " + std::to_string(c->points) +
                           " points on the map, offset " + Fixed(c->offset_mm, 3) +
                           " mm, 95% within " + Fixed(c->p95_abs_mm, 3) + " mm, " +
                           std::to_string(c->outliers) + " beyond " + Fixed(c->tolerance_mm, 1) +
                           " mm";
  map->detail += "; vs points: " + what;
  if (c->Consistent()) return;
  warnings->push_back(Label(t) + ": deviation_map_csv disagrees with its points (" + what +
                      "; worst at (" + Fixed(c->worst_x_mm, 2) + ", " + Fixed(c->worst_y_mm, 2) +
                      "): point d " + Fixed(c->worst_point_d_mm, 3) + " mm, map d " +
                      Fixed(c->worst_map_d_mm, 3) + " mm)");
}

// Reads every optional file of a trial; problems become warnings.
TrialData LoadTrialData(const fs::path& dir, const TrialResult& t, const ReportOptions& options,
                        std::vector<std::string>* warnings) {
  TrialData data;
  data.trial = &t;
  data.files.reserve(4);  // References into it are held while it grows.
  auto status = [&](const char* label, const std::string& given) -> FileStatus& {
    data.files.push_back({label, given, given.empty() ? "not given" : "", ""});
    FileStatus& s = data.files.back();
    if (!given.empty() && !fs::is_regular_file(Resolve(dir, given))) {
      s.state = "missing";
      warnings->push_back(Label(t) + ": " + label + " '" + given + "' does not exist");
    }
    return s;
  };
  auto fail = [&](FileStatus& s, const std::exception& e) {
    s.state = "unreadable";
    s.detail = e.what();
    warnings->push_back(Label(t) + ": " + s.label + ": " + e.what());
  };

  FileStatus& dev = status("deviations_csv", t.files.deviations_csv);
  if (dev.state.empty()) {
    try {
      data.deviations = ReadDeviations(Resolve(dir, t.files.deviations_csv));
      data.recomputed = ComputeDeviationStats(data.deviations);
      dev.state = "ok";
      dev.detail = std::to_string(data.deviations.size()) + " points";
      const DeviationStats& r = *data.recomputed;
      const double tol = options.consistency_tolerance_mm;
      std::vector<std::string> off;
      if (static_cast<std::int64_t>(r.n) != t.n) off.push_back("n " + std::to_string(r.n));
      if (std::abs(r.rms_mm - t.rms_mm) > tol) off.push_back("rms " + Fixed(r.rms_mm, 5));
      if (std::abs(r.var_mm2 - t.var_mm2) > tol) off.push_back("var " + Fixed(r.var_mm2, 5));
      if (std::abs(r.min_mm - t.min_mm) > tol) off.push_back("min " + Fixed(r.min_mm, 5));
      if (std::abs(r.max_mm - t.max_mm) > tol) off.push_back("max " + Fixed(r.max_mm, 5));
      if (std::abs(r.mean_mm - t.mean_mm) > tol) off.push_back("mean " + Fixed(r.mean_mm, 5));
      if (off.empty()) {
        data.consistency = "consistent";
      } else {
        std::string what;
        for (const auto& o : off) what += (what.empty() ? "" : ", ") + o;
        data.consistency = "recomputed from the deviations file: " + what;
        warnings->push_back(Label(t) + ": results.json disagrees with deviations_csv (" + what +
                            ")");
      }
    } catch (const std::exception& e) {
      data.deviations.clear();
      fail(dev, e);
    }
  }
  FileStatus& map = status("deviation_map_csv", t.files.deviation_map_csv);
  if (map.state.empty()) {
    try {
      data.map = ReadDeviationMap(Resolve(dir, t.files.deviation_map_csv));
      map.state = "ok";
      map.detail = std::to_string(data.map->points) + " points, grid " +
                   std::to_string(data.map->nx) + " x " + std::to_string(data.map->ny);
    } catch (const std::exception& e) {
      fail(map, e);
    }
  }
  data.map_note = map.state == "ok" ? "" : "no deviation map (" + map.state + ")";
  if (data.map && !data.deviations.empty()) CheckMap(dir, t, &data, &map, warnings);
  FileStatus& mesh = status("mesh_ply", t.files.mesh_ply);
  if (mesh.state.empty()) {
    try {
      const auto loaded = geometry::LoadMesh(Resolve(dir, t.files.mesh_ply));
      mesh.state = "ok";
      mesh.detail = std::to_string(loaded.mesh.num_triangles()) + " triangles";
    } catch (const std::exception& e) {
      fail(mesh, e);
    }
  }
  FileStatus& cloud = status("cloud_pcd", t.files.cloud_pcd);
  if (cloud.state.empty()) {
    try {
      // The PCD header names the point count; the body is not needed here.
      const std::string text = ReadFileToString(Resolve(dir, t.files.cloud_pcd));
      const auto at = text.find("\nPOINTS ");
      ATC_THROW_UNLESS(
          text.rfind("# .PCD", 0) == 0 || text.rfind("VERSION", 0) == 0 || at != std::string::npos,
          "not a PCD file (no PCD header)");
      cloud.state = "ok";
      cloud.detail = at == std::string::npos
                         ? std::to_string(text.size()) + " bytes"
                         : text.substr(at + 8, text.find('\n', at + 1) - at - 8) + " points";
    } catch (const std::exception& e) {
      fail(cloud, e);
    }
  }
  return data;
}

// Renders the figures in a scratch folder and copies them (and their scripts
// and data, for re-rendering) into dir/figures atomically.
std::map<std::string, std::string> RenderFigures(const std::vector<internal::FigureJob>& jobs,
                                                 const fs::path& gnuplot, const fs::path& dir,
                                                 const ReportOptions& options,
                                                 std::vector<fs::path>* written) {
  std::map<std::string, std::string> svgs;
  if (jobs.empty()) return svgs;
  const ScratchDir scratch;
  const fs::path work = scratch.path() / "gnuplot";
  fs::create_directories(work);
  for (const auto& job : jobs) {
    const fs::path script = work / (job.stem + ".gp");
    WriteFileAtomically(script, job.script);
    for (const auto& [name, contents] : job.data) WriteFileAtomically(work / name, contents);
    RunGnuplot(gnuplot, script, work, options.gnuplot_timeout_s);
    for (const char* format : internal::kFigureFormats) {
      const fs::path out = scratch.path() / (job.stem + "." + format);
      ATC_THROW_UNLESS(fs::is_regular_file(out) && fs::file_size(out) > 0,
                       "gnuplot wrote no " << out.filename().string());
      const std::string bytes = ReadFileToString(out);
      const fs::path target = dir / "figures" / out.filename();
      WriteFileAtomically(target, bytes);
      written->push_back(target);
      if (std::string(format) == "svg") svgs[job.stem] = bytes;
    }
    const fs::path kept = dir / "figures" / "gnuplot";
    WriteFileAtomically(kept / (job.stem + ".gp"), job.script);
    written->push_back(kept / (job.stem + ".gp"));
    for (const auto& [name, contents] : job.data) WriteFileAtomically(kept / name, contents);
  }
  return svgs;
}

std::string FigureHtml(const std::map<std::string, std::string>& svgs, const std::string& stem,
                       const std::string& caption) {
  const auto it = svgs.find(stem);
  if (it == svgs.end()) return "";
  return "<figure id=\"" + stem + "\"><img alt=\"" + HtmlEscape(caption) +
         "\" src=\"data:image/svg+xml;base64," + internal::Base64(it->second) + "\"><figcaption>" +
         HtmlEscape(caption) + " <span class=\"files\">Files: figures/" + stem +
         ".svg, .png, .pdf</span></figcaption></figure>\n";
}

std::string Cell(const std::optional<double>& v, int digits) {
  return v ? Fixed(*v, digits) : "&ndash;";
}

std::string ComparisonHtml(const ComparisonTable& t) {
  std::ostringstream h;
  h << "<table class=\"cmp\"><caption>" << HtmlEscape(t.caption) << "</caption>\n<thead><tr>"
    << "<th rowspan=\"2\">Trial</th><th rowspan=\"2\">Mode</th>"
    << "<th colspan=\"8\" class=\"run\">This run</th><th colspan=\"5\" class=\"paper\">"
    << HtmlEscape(PaperColumnsHeading(t.geometry)) << "</th></tr>\n<tr>"
    << "<th>n</th><th>&delta;<sub>rms</sub> [mm]</th><th>&delta;<sub>var</sub> [mm&sup2;]</th>"
    << "<th>&delta;<sub>min</sub> [mm]</th><th>&delta;<sub>max</sub> [mm]</th><th>mean [mm]</th>"
    << "<th>PV<sub>MZ</sub> [mm]</th><th>milling time [s]</th>"
    << "<th>n</th><th>&delta;<sub>rms</sub></th><th>&delta;<sub>var</sub></th>"
    << "<th>&delta;<sub>min</sub></th><th>&delta;<sub>max</sub></th></tr></thead>\n<tbody>\n";
  for (const auto& r : t.rows) {
    h << "<tr><td>" << r.trial << "</td><td class=\"mode " << r.mode << "\">" << r.mode << "</td>";
    if (r.run) {
      const TrialResult& x = *r.run;
      h << "<td>" << x.n << "</td><td>" << Fixed(x.rms_mm, 3) << "</td><td>" << Fixed(x.var_mm2, 4)
        << "</td><td>" << Fixed(x.min_mm, 3) << "</td><td>" << Fixed(x.max_mm, 3) << "</td><td>"
        << Fixed(x.mean_mm, 3) << "</td><td>" << Cell(x.pv_minzone_mm, 3) << "</td><td>"
        << Cell(x.milling_time_s, 1) << "</td>";
    } else {
      for (int i = 0; i < 8; ++i) h << "<td class=\"none\">&ndash;</td>";
    }
    if (r.paper) {
      const auto& p = *r.paper;
      h << "<td class=\"p\">" << p.n << "</td><td class=\"p\">" << Fixed(p.rms_mm, 2)
        << "</td><td class=\"p\">" << Fixed(p.var_mm2, 2) << "</td><td class=\"p\">"
        << Fixed(p.min_mm, 2) << "</td><td class=\"p\">" << Fixed(p.max_mm, 2) << "</td>";
    } else {
      for (int i = 0; i < 5; ++i) h << "<td class=\"none\">&ndash;</td>";
    }
    h << "</tr>\n";
  }
  h << "</tbody></table>\n";
  return h.str();
}

// Mean over trials per mode: the paper's conclusion (SM < EM < PCM) at a glance.
std::string ModeSummaryHtml(const ComparisonTable& t) {
  struct Acc {
    double rms = 0, min = 0, max = 0;
    int count = 0;
  };
  std::map<std::string, std::pair<Acc, Acc>> by_mode;  // run, paper
  for (const auto& r : t.rows) {
    auto& [run, paper] = by_mode[r.mode];
    if (r.run) {
      run.rms += r.run->rms_mm;
      run.min += r.run->min_mm;
      run.max += r.run->max_mm;
      ++run.count;
    }
    if (r.paper) {
      paper.rms += r.paper->rms_mm;
      paper.min += r.paper->min_mm;
      paper.max += r.paper->max_mm;
      ++paper.count;
    }
  }
  std::ostringstream h;
  h << "<table class=\"summary\"><caption>Mean over trials per mode (" << Pretty(t.geometry)
    << ")</caption><thead><tr><th>Mode</th><th>trials</th><th>mean &delta;<sub>rms</sub></th>"
    << "<th>mean &delta;<sub>min</sub></th><th>mean &delta;<sub>max</sub></th>"
    << "<th>paper trials</th><th>paper mean &delta;<sub>rms</sub></th><th>paper mean "
       "&delta;<sub>min</sub></th><th>paper mean &delta;<sub>max</sub></th></tr></thead><tbody>\n";
  for (const ReportMode& m : kReportModes) {
    const char* mode = m.name;
    const auto it = by_mode.find(mode);
    if (it == by_mode.end()) continue;
    const auto& [run, paper] = it->second;
    auto cells = [&](const Acc& a, int d) {
      if (a.count == 0)
        return std::string("<td>0</td><td>&ndash;</td><td>&ndash;</td><td>&ndash;</td>");
      return "<td>" + std::to_string(a.count) + "</td><td>" + Fixed(a.rms / a.count, d) +
             "</td><td>" + Fixed(a.min / a.count, d) + "</td><td>" + Fixed(a.max / a.count, d) +
             "</td>";
    };
    // The paper never milled in the mode of its outlook (SAM): no count, not 0.
    const std::string paper_cells =
        m.in_paper ? cells(paper, 2)
                   : "<td>&ndash;</td><td>&ndash;</td><td>&ndash;</td><td>&ndash;</td>";
    h << "<tr><td class=\"mode " << mode << "\">" << mode << "</td>" << cells(run, 3) << paper_cells
      << "</tr>\n";
  }
  h << "</tbody></table>\n";
  return h.str();
}

// A trial's fit status: converged, not converged (flagged), or not recorded.
std::string FitCell(const TrialResult& t) {
  if (!t.fit) return "<td class=\"na\">not recorded</td>";
  const std::string what =
      HtmlEscape(t.fit->termination.empty() ? std::string("-") : t.fit->termination) + ", " +
      std::to_string(t.fit->iterations) + " iterations";
  return std::string("<td class=\"") + (t.fit->converged ? "ok" : "warn") + "\">" + what + "</td>";
}

std::string TrialsHtml(const std::vector<TrialData>& data) {
  std::ostringstream h;
  h << "<table class=\"trials\"><thead><tr><th>#</th><th>geometry</th><th>trial</th><th>mode</th>"
       "<th>operator</th><th>seed</th><th>n</th><th>check against deviations</th>"
       "<th>fit</th><th>model</th><th>files</th></tr></thead><tbody>\n";
  for (const auto& d : data) {
    const TrialResult& t = *d.trial;
    h << "<tr><td>" << t.index << "</td><td>" << Pretty(t.geometry) << "</td><td>" << t.trial
      << "</td><td class=\"mode " << t.mode << "\">" << t.mode << "</td><td>"
      << HtmlEscape(t.operator_name) << "</td><td><code>" << t.seed << "</code></td><td>" << t.n
      << "</td><td class=\"" << (d.consistency == "consistent" ? "ok" : "warn") << "\">"
      << HtmlEscape(d.consistency.empty() ? "no deviations file" : d.consistency) << "</td>"
      << FitCell(t) << "<td><code>" << HtmlEscape(t.model_json.empty() ? "-" : t.model_json)
      << "</code></td><td><ul class=\"files\">";
    for (const auto& f : d.files) {
      h << "<li class=\""
        << (f.state == "ok"          ? "ok"
            : f.state == "not given" ? "na"
                                     : "warn")
        << "\"><b>" << f.label << "</b>: " << HtmlEscape(f.given.empty() ? "" : f.given + " ")
        << "(" << f.state << (f.detail.empty() ? "" : ": " + HtmlEscape(f.detail)) << ")</li>";
    }
    h << "</ul></td></tr>\n";
  }
  h << "</tbody></table>\n";
  return h.str();
}

constexpr const char* kCssHead = R"css(
body{font-family:"DejaVu Sans",Arial,sans-serif;margin:24px auto;max-width:1180px;color:#222;
line-height:1.4;padding:0 12px}
h1{font-size:1.6em;margin-bottom:.2em}h2{border-bottom:2px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.8em 0;font-size:.86em}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right;vertical-align:top}
th{background:#f2f2f2}caption{text-align:left;font-weight:bold;padding:4px 0}
th.run{background:#e3eef8;text-align:center}th.paper{text-align:center}th.paper,td.p{background:#f7f3e8}td.none{color:#aaa;text-align:center}
)css";

// After ModeCss, which writes the line "td.mode{...}td.PCM{color:...}...".
constexpr const char* kCssTail =
    R"css(table.trials td{text-align:left}table.trials code{font-size:.9em;word-break:break-all}
ul.files{margin:0;padding-left:1.1em}li.ok{color:#1a7f37}li.warn,td.warn{color:#b35900}li.na{color:#888}
td.ok{color:#1a7f37}figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd;cursor:zoom-in}
figure img.zoom{max-width:none;cursor:zoom-out}figcaption{font-size:.9em;color:#444}
span.files{color:#888}pre{background:#f6f8fa;border:1px solid #ddd;padding:10px;overflow:auto;
font-size:.85em;max-height:480px}ul.warnings li{color:#b35900}dl.meta{display:grid;
grid-template-columns:max-content auto;gap:2px 14px}dl.meta dt{font-weight:bold}dl.meta dd{margin:0}
p.note{font-size:.9em;color:#444}
)css";

// The colours of the modes' table cells: the paper's always (the page of a
// run without SAM is as before SAM was known), SAM's when the run has it.
std::string ModeCss(const RunResults& run) {
  std::string css = "td.mode{font-weight:bold;text-align:left}";
  for (const ReportMode& m : kReportModes) {
    const bool in_run = std::any_of(run.trials.begin(), run.trials.end(),
                                    [&](const TrialResult& t) { return t.mode == m.name; });
    if (m.in_paper || in_run) css += "td." + std::string(m.name) + "{color:" + m.colour + "}";
  }
  return css + "\n";
}

constexpr const char* kScript = R"js(
document.querySelectorAll('figure img').forEach(function (img) {
  img.addEventListener('click', function () { img.classList.toggle('zoom'); });
});
)js";

}  // namespace

void ReportOptions::Validate() const {
  ATC_THROW_UNLESS(std::isfinite(gnuplot_timeout_s) && gnuplot_timeout_s > 0,
                   "ReportOptions.gnuplot_timeout_s must be > 0 (got " << gnuplot_timeout_s << ")");
  ATC_THROW_UNLESS(std::isfinite(consistency_tolerance_mm) && consistency_tolerance_mm >= 0,
                   "ReportOptions.consistency_tolerance_mm must be >= 0 (got "
                       << consistency_tolerance_mm << ")");
  ATC_THROW_UNLESS(
      reference_dir.empty() || fs::is_directory(reference_dir),
      "ReportOptions.reference_dir '" << reference_dir.string() << "' is not a directory");
}

namespace {

struct LoadedRun {
  fs::path results_path;
  RunResults run;
  fs::path gnuplot;
};

// Step 1: the run's results and the renderer, both before anything is written.
LoadedRun LoadRun(const fs::path& dir, const ReportOptions& options) {
  options.Validate();
  ATC_THROW_UNLESS(fs::is_directory(dir), dir.string() << ": not a directory");
  LoadedRun loaded;
  loaded.results_path = dir / "results.json";
  ATC_THROW_UNLESS(fs::is_regular_file(loaded.results_path),
                   loaded.results_path.string() << ": no such file (the run's results, see "
                                                   "reports/README.md)");
  loaded.run = LoadRunResults(loaded.results_path);
  // A report without figures is not a report.
  loaded.gnuplot = FindGnuplot(options.gnuplot);
  return loaded;
}

// The paper's two geometries, then the run's others in order of appearance.
std::vector<std::string> ReportGeometries(const RunResults& run) {
  std::vector<std::string> out(std::begin(kPaperGeometries), std::end(kPaperGeometries));
  for (const auto& g : run.Geometries()) {
    if (std::find(out.begin(), out.end(), g) == out.end()) out.push_back(g);
  }
  return out;
}

// Step 2: one comparison table per geometry; only the paper's geometries have
// paper (or --reference) columns.
std::vector<ComparisonTable> BuildTables(const RunResults& run, const ReportOptions& options) {
  std::vector<ComparisonTable> tables;
  for (const auto& g : ReportGeometries(run)) {
    datasets::ReferenceTable reference;
    if (!PaperTableName(g).empty()) {
      reference = options.reference_dir.empty()
                      ? datasets::PaperReferenceTable(g)
                      : datasets::ReadReferenceTable(options.reference_dir /
                                                     datasets::ReferenceTableFileName(g));
    }
    tables.push_back(BuildComparison(run, g, reference));
  }
  return tables;
}

// Step 3: every trial's files (their problems become warnings), after the
// warning about the toolkit version and before those about the fits.
std::vector<TrialData> LoadAllTrialData(const fs::path& dir, const RunResults& run,
                                        const ReportOptions& options,
                                        std::vector<std::string>* warnings) {
  if (run.toolkit_version != kVersion) {
    warnings->push_back("results.json was written by ATC " + run.toolkit_version +
                        ", this report by ATC " + kVersion);
  }
  std::vector<TrialData> data;
  for (const auto& t : run.trials) data.push_back(LoadTrialData(dir, t, options, warnings));
  for (const auto& t : run.trials) {
    if (t.fit && !t.fit->converged) {
      warnings->push_back(
          Label(t) + ": the fit did not converge (" +
          (t.fit->termination.empty() ? "no termination given" : t.fit->termination) + " after " +
          std::to_string(t.fit->iterations) +
          " iterations); its deviations are not from a least-squares reference");
    }
  }
  return data;
}

struct FigurePlan {
  std::vector<internal::FigureJob> jobs;
  std::map<std::string, std::string> captions;
};

// Step 4: the boxplot (cf. Figs. 12, 13) and the deviation maps (cf. Fig. 11)
// of one geometry; nothing when the run has no trials of it.
void AddGeometryFigures(const ComparisonTable& table, const std::vector<TrialData>& data,
                        FigurePlan* plan) {
  const std::string& g = table.geometry;
  std::vector<internal::BoxCategory> boxes;
  std::vector<internal::MapPanel> panels;
  std::vector<const DeviationMap*> maps;
  for (const auto& row : table.rows) {
    if (!row.run) continue;
    const TrialData* d = nullptr;
    for (const auto& x : data) {
      if (x.trial->index == row.run->index) d = &x;
    }
    internal::BoxCategory box{row.trial, row.mode, d->deviations, std::nullopt, std::nullopt};
    if (row.paper) {
      box.paper_min_mm = row.paper->min_mm;
      box.paper_max_mm = row.paper->max_mm;
    }
    boxes.push_back(std::move(box));
    panels.push_back({row.trial, row.mode, d->map ? &*d->map : nullptr, d->map_note});
    if (d->map) maps.push_back(&*d->map);
  }
  if (boxes.empty()) return;
  const std::string box_stem = BoxplotStem(g);
  std::string box_title, figure;
  if (g == "cuboid") {
    box_title = "Deviations to the regression plane per trial and mode (cuboid; cf. paper Fig. 12)";
    figure = "Fig. 12 of this run";
  } else if (g == "half_sphere") {
    box_title =
        "Deviations after the sphere fit, R from CAD, centre fitted (half sphere; cf. paper "
        "Fig. 13)";
    figure = "Fig. 13 of this run";
  } else {
    box_title = "Deviations per trial and mode (" + Pretty(g) + ")";
    figure = "Boxplots of this run (" + Pretty(g) + ")";
  }
  plan->jobs.push_back(internal::BoxplotFigure(box_stem, box_title, PaperTableName(g), boxes));
  plan->captions[box_stem] =
      figure +
      ": boxplots of the signed deviation of every digitized point (box: 25th to "
      "75th percentile, line: median, whiskers: most extreme points within 1.5 IQR, crosses: "
      "outliers)" +
      (PaperTableName(g).empty() ? ""
                                 : "; triangles: the paper's min and max of the same trial "
                                   "and mode") +
      ".";
  const std::string map_stem = MapStem(g);
  const double limit = internal::MapColourLimit(maps);
  plan->jobs.push_back(internal::MapFigure(map_stem,
                                           "Signed deviation of the milled " + Pretty(g) +
                                               " from the nominal surface (cf. paper Fig. 11)",
                                           panels, limit));
  plan->captions[map_stem] = "Fig. 11 of this run (" + Pretty(g) +
                             "): signed deviation d of the milled surface from the nominal "
                             "surface over x, y (red: d > 0, material left above the nominal "
                             "surface; blue: d < 0, cut below it), one colour scale of +-" +
                             Fixed(limit, 2) + " mm (99th percentile of |d|) for all panels" +
                             MapRangeNote(maps, limit) + ".";
}

// Step 5: tables.md, tables.csv and tables.tex (and cut_planes.csv).
void WriteTables(const fs::path& dir, const std::vector<ComparisonTable>& tables,
                 std::vector<fs::path>* written) {
  // The osteotomy's cut planes follow the paper's tables in tables.md, and
  // have a CSV of their own (only written when the run has them).
  const std::pair<const char*, std::string> table_files[] = {
      {"tables.md", TablesMarkdown(tables) + CutPlanesMarkdown(tables)},
      {"tables.csv", TablesCsv(tables)},
      {"tables.tex", TablesLatex(tables) + CutPlanesLatex(tables)},
      {"cut_planes.csv", CutPlanesCsv(tables)}};
  for (const auto& [name, text] : table_files) {
    if (text.empty()) continue;
    WriteFileAtomically(dir / name, text);
    written->push_back(dir / name);
  }
}

std::string MetaHtml(const LoadedRun& loaded, const std::vector<ComparisonTable>& tables) {
  const RunResults& run = loaded.run;
  std::ostringstream h;
  h << "<dl class=\"meta\"><dt>results</dt><dd>" << HtmlEscape(loaded.results_path.string())
    << "</dd><dt>run toolkit version</dt><dd>" << HtmlEscape(run.toolkit_version)
    << "</dd><dt>run source revision</dt><dd>"
    << HtmlEscape(run.git_describe.empty() ? "(not recorded)" : run.git_describe)
    << "</dd><dt>report toolkit version</dt><dd>ATC " << kVersion << "</dd><dt>seed</dt><dd>"
    << (run.config_seed ? std::to_string(*run.config_seed) : std::string("(config has no seed)"))
    << "; per trial in <a href=\"#trials\">Trials</a></dd><dt>trials</dt><dd>";
  for (std::size_t i = 0; i < tables.size(); ++i) {
    h << (i ? ", " : "") << run.Trials(tables[i].geometry).size() << " "
      << HtmlEscape(Pretty(tables[i].geometry));
  }
  h << "</dd></dl>\n";
  return h.str();
}

// Step 6: the self-contained page.
std::string ReportHtml(const LoadedRun& loaded, const std::vector<ComparisonTable>& tables,
                       const std::vector<TrialData>& data, const std::vector<std::string>& warnings,
                       const FigurePlan& plan, const std::map<std::string, std::string>& svgs,
                       const std::string& analysis_html) {
  const auto caption = [&](const std::string& stem) {
    const auto it = plan.captions.find(stem);
    return it == plan.captions.end() ? std::string() : it->second;
  };
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
    << "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; "
       "style-src 'unsafe-inline'; script-src 'unsafe-inline'\">\n"
    << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
    << "<title>ATC accuracy report</title>\n<style>" << kCssHead << ModeCss(loaded.run) << kCssTail
    << "</style></head>\n<body>\n";
  h << "<h1>ATC accuracy report</h1>\n<p class=\"note\">" << RunScopeHtml(loaded.run)
    << " as measured in this run. Self-contained page: every figure is inline.</p>\n";
  h << MetaHtml(loaded, tables);
  h << "<h2 id=\"warnings\">Missing or inconsistent inputs</h2>\n";
  if (warnings.empty()) {
    h << "<p>None: every file named in results.json was read and agrees with it.</p>\n";
  } else {
    h << "<ul class=\"warnings\">";
    for (const auto& w : warnings) h << "<li>" << HtmlEscape(w) << "</li>";
    h << "</ul>\n";
  }
  h << "<h2 id=\"tables\">Tables 1 and 2: this run beside the paper</h2>\n"
    << "<p class=\"note\">&delta;<sub>min</sub> is the most negative and &delta;<sub>max</sub> "
       "the most positive signed deviation. The paper prints these under swapped labels (its "
       "&delta;<sub>max</sub> column holds the negative values); they are shown here by what they "
       "are. &delta;<sub>var</sub> is the population variance (/n). Paper values have two "
       "decimals as printed. Also in tables.md, tables.csv and tables.tex.</p>\n";
  if (std::any_of(loaded.run.trials.begin(), loaded.run.trials.end(), [](const TrialResult& t) {
        const ReportMode* m = FindReportMode(t.mode);
        return m != nullptr && !m->in_paper;
      })) {
    h << "<p class=\"note\">SAM is the semi-automatic mode of the paper's outlook (Sec. 4), "
         "which the paper did not measure: its paper cells are empty (&ndash;).</p>\n";
  }
  for (const auto& t : tables) h << ComparisonHtml(t) << ModeSummaryHtml(t);
  h << "<h2 id=\"boxplots\">Figs. 12 and 13: deviations per trial and mode</h2>\n";
  bool any_box = false;
  for (const auto& t : tables) {
    const std::string stem = BoxplotStem(t.geometry);
    const std::string f = FigureHtml(svgs, stem, caption(stem));
    any_box |= !f.empty();
    h << f;
  }
  if (!any_box) h << "<p>No trials.</p>\n";
  h << "<h2 id=\"maps\">Fig. 11: deviation maps of the milled surfaces</h2>\n";
  for (const auto& t : tables) {
    const std::string stem = MapStem(t.geometry);
    const std::string f = FigureHtml(svgs, stem, caption(stem));
    h << (f.empty() ? "<p>No " + HtmlEscape(Pretty(t.geometry)) + " trials.</p>\n" : f);
  }
  // The volumes against the plan after the paper's figures, which stay on the first screens.
  h << internal::PlanVolumesHtml(tables);
  h << internal::CutPlanesHtml(tables);  // Nothing without osteotomy trials.
  h << analysis_html;  // Statistics across users, then the 3D view of the surfaces.
  h << "<h2 id=\"trials\">Trials</h2>\n" << TrialsHtml(data);
  h << "<h2 id=\"config\">Configuration</h2>\n<pre>" << HtmlEscape(loaded.run.config_json)
    << "</pre>\n";
  h << "<p class=\"note\">Generated by <code>atc report</code> (ATC " << kVersion
    << "); figures rendered by gnuplot (" << HtmlEscape(loaded.gnuplot.string())
    << "); scripts and data in figures/gnuplot/.</p>\n";
  h << "<script>" << kScript << "</script>\n</body></html>\n";
  return h.str();
}

}  // namespace

ReportSummary GenerateReport(const fs::path& dir, const ReportOptions& options) {
  const LoadedRun loaded = LoadRun(dir, options);
  const RunResults& run = loaded.run;
  ReportSummary summary;
  const std::vector<ComparisonTable> tables = BuildTables(run, options);
  const std::vector<TrialData> data = LoadAllTrialData(dir, run, options, &summary.warnings);
  FigurePlan plan;
  for (const auto& table : tables) AddGeometryFigures(table, data, &plan);
  const auto svgs = RenderFigures(plan.jobs, loaded.gnuplot, dir, options, &summary.files);
  WriteTables(dir, tables, &summary.files);
  const ModeStatistics statistics = ComputeModeStatistics(run);
  WriteModeStatisticsFiles(dir, statistics, &summary.files);
  const std::string analysis_html =
      ModeStatisticsHtml(statistics) +
      internal::SurfaceViewHtml(internal::ReadSurfacePoints(dir, run));
  WriteFileAtomically(dir / "report.html", ReportHtml(loaded, tables, data, summary.warnings, plan,
                                                      svgs, analysis_html));
  summary.files.push_back(dir / "report.html");
  return summary;
}

}  // namespace atc::reports
