// study.html: the spread of a study's replicates beside the paper's three
// trials. The forest plot is written as SVG here (no gnuplot): a few lines
// and markers, and the page stays readable where gnuplot is not installed.
#include "atc/reports/study_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <sstream>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/json_fields.h"
#include "atc/reports/modes.h"

#include "encoding.h"

namespace atc::reports {
namespace {

namespace fs = std::filesystem;
using internal::HtmlEscape;
using nlohmann::json;

// One interval of the plot: a mean and its 95 % interval (null: not drawn).
struct Interval {
  std::optional<double> mean, low, high;
};

struct Cell {
  std::string geometry, mode;
  Interval ours, paper;
  double sd_mm{0.0};
  std::optional<double> within;
  int replicates{0};
};

// A number field that must be present and may be null (a statistic of too
// few values): anything else is an error naming it.
std::optional<double> OptNumber(const JsonFields& f, std::string_view key) {
  if (f.Value(key).is_null()) return std::nullopt;
  return f.Number(key, FieldRange::Any());
}

std::vector<Cell> ReadCells(const JsonFields& doc) {
  std::vector<Cell> cells;
  for (const JsonFields& c : doc.Objects("cells")) {
    Cell cell;
    cell.geometry = c.String("geometry");
    cell.mode = c.String("mode");
    cell.ours = {OptNumber(c, "mean_rms_mm"), OptNumber(c, "ci95_low_mm"),
                 OptNumber(c, "ci95_high_mm")};
    cell.paper = {OptNumber(c, "paper_mean_mm"), OptNumber(c, "paper_ci95_low_mm"),
                  OptNumber(c, "paper_ci95_high_mm")};
    cell.sd_mm = OptNumber(c, "sd_rms_mm").value_or(NAN);
    cell.within = OptNumber(c, "within_0_05_fraction");
    // Only counted: a replicate whose mean is undefined is written as null.
    const json& means = c.Value("replicate_means_mm");
    if (!means.is_array()) c.Expected("replicate_means_mm", "an array", means);
    cell.replicates = static_cast<int>(means.size());
    cells.push_back(cell);
  }
  return cells;
}

std::string Fmt(std::optional<double> v, const char* format = "%.3f") {
  if (!v || !std::isfinite(*v)) return "&ndash;";
  char buf[48];
  std::snprintf(buf, sizeof(buf), format, *v);
  return buf;
}

// A tick step of 1, 2 or 5 times a power of ten giving about six ticks.
double TickStep(double span) {
  const double raw = span / 6.0;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * p >= raw) return m * p;
  }
  return 10.0 * p;
}

std::string ForestSvg(const std::vector<Cell>& cells) {
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& c : cells) {
    for (const Interval* iv : {&c.ours, &c.paper}) {
      for (const auto& v : {iv->mean, iv->low, iv->high}) {
        if (v && std::isfinite(*v)) {
          lo = std::min(lo, *v);
          hi = std::max(hi, *v);
        }
      }
    }
  }
  if (!(lo <= hi)) return "<p>No interval to plot.</p>";
  const double pad = std::max(0.02, 0.05 * (hi - lo));
  lo -= pad;
  hi += pad;
  const double step = TickStep(hi - lo);
  const int label_w = 170, plot_w = 460, row_h = 16, top = 24, bottom = 34;
  std::vector<std::string> geometries;
  for (const auto& c : cells) {
    if (std::find(geometries.begin(), geometries.end(), c.geometry) == geometries.end())
      geometries.push_back(c.geometry);
  }
  const int rows = static_cast<int>(cells.size()) * 2 + static_cast<int>(geometries.size());
  const int height = top + rows * row_h + bottom;
  const int width = label_w + plot_w + 20;
  auto X = [&](double v) { return label_w + (v - lo) / (hi - lo) * plot_w; };
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
    << "\" viewBox=\"0 0 " << width << " " << height
    << "\" font-family=\"sans-serif\" font-size=\"11\" role=\"img\" "
       "aria-label=\"Forest plot of mean delta_rms with 95 % intervals\">\n"
    << "<text x=\"" << label_w
    << "\" y=\"14\">mean &#948;rms and 95 % t interval (mm): "
       "&#9679; this study (over replicates), &#9633; paper (over its 3 trials)</text>\n";
  const double axis_y = top + rows * row_h + 4;
  for (double t = std::ceil(lo / step) * step; t <= hi + 1e-12; t += step) {
    s << "<line x1=\"" << X(t) << "\" y1=\"" << top << "\" x2=\"" << X(t) << "\" y2=\"" << axis_y
      << "\" stroke=\"#ddd\"/>\n<text x=\"" << X(t) << "\" y=\"" << axis_y + 14
      << "\" text-anchor=\"middle\">" << Fmt(t, "%.2f") << "</text>\n";
  }
  int row = 0;
  for (const auto& g : geometries) {
    s << "<text x=\"4\" y=\"" << top + row * row_h + 12 << "\" font-weight=\"bold\">"
      << HtmlEscape(g) << "</text>\n";
    ++row;
    for (const auto& c : cells) {
      if (c.geometry != g) continue;
      for (int which = 0; which < 2; ++which) {
        const Interval& iv = which == 0 ? c.ours : c.paper;
        const double y = top + row * row_h + 8;
        s << "<text x=\"14\" y=\"" << y + 4 << "\">" << HtmlEscape(c.mode) << " "
          << (which == 0 ? "study" : "paper") << "</text>\n";
        // Ours in the mode's colour of the experiment report, the paper's grey.
        const char* colour = which == 0 ? ReportModeColour(c.mode) : "#555";
        if (iv.low && iv.high && std::isfinite(*iv.low) && std::isfinite(*iv.high)) {
          s << "<line x1=\"" << X(*iv.low) << "\" y1=\"" << y << "\" x2=\"" << X(*iv.high)
            << "\" y2=\"" << y << "\" stroke=\"" << colour << "\" stroke-width=\"2\"/>\n";
        }
        if (iv.mean && std::isfinite(*iv.mean)) {
          if (which == 0) {
            s << "<circle cx=\"" << X(*iv.mean) << "\" cy=\"" << y << "\" r=\"4\" fill=\"" << colour
              << "\"/>\n";
          } else {
            s << "<rect x=\"" << X(*iv.mean) - 4 << "\" y=\"" << y - 4
              << "\" width=\"8\" height=\"8\" fill=\"white\" stroke=\"" << colour << "\"/>\n";
          }
        }
        ++row;
      }
    }
  }
  s << "<line x1=\"" << label_w << "\" y1=\"" << axis_y << "\" x2=\"" << label_w + plot_w
    << "\" y2=\"" << axis_y << "\" stroke=\"black\"/>\n</svg>\n";
  return s.str();
}

std::string CellTable(const std::vector<Cell>& cells) {
  std::ostringstream s;
  s << "<table><tr><th>geometry</th><th>mode</th><th>replicates</th><th>mean (mm)</th>"
       "<th>SD (mm)</th><th>95 % CI (mm)</th><th>paper mean (mm)</th><th>paper 95 % CI (mm)</th>"
       "<th>within 0.05 mm</th></tr>\n";
  for (const auto& c : cells) {
    s << "<tr><td>" << HtmlEscape(c.geometry) << "</td><td>" << HtmlEscape(c.mode) << "</td><td>"
      << c.replicates << "</td><td>" << Fmt(c.ours.mean) << "</td><td>" << Fmt(c.sd_mm)
      << "</td><td>[" << Fmt(c.ours.low) << ", " << Fmt(c.ours.high) << "]</td><td>"
      << Fmt(c.paper.mean) << "</td><td>[" << Fmt(c.paper.low) << ", " << Fmt(c.paper.high)
      << "]</td><td>"
      << Fmt(c.within ? std::optional<double>(*c.within * 100.0) : std::nullopt, "%.0f %%")
      << "</td></tr>\n";
  }
  return s.str() + "</table>\n";
}

std::string OrderingTable(const JsonFields& doc) {
  std::ostringstream s;
  s << "<table><tr><th>geometry</th><th>order</th><th>replicates in order</th><th>step</th>"
       "<th>step holds</th><th>mean difference (mm)</th><th>paired t</th><th>p (t)</th>"
       "<th>p (Wilcoxon)</th></tr>\n";
  for (const JsonFields& o : doc.Objects("orderings")) {
    const std::vector<JsonFields> steps = o.Objects("steps");
    const std::string head =
        "<td>" + HtmlEscape(o.String("geometry")) + "</td><td>" + HtmlEscape(o.String("order")) +
        "</td><td>" + Fmt(OptNumber(o, "fraction").value_or(NAN) * 100.0, "%.0f %%") + "</td>";
    if (steps.empty()) s << "<tr>" << head << "<td colspan=\"6\">one mode only</td></tr>\n";
    for (std::size_t k = 0; k < steps.size(); ++k) {
      const JsonFields& st = steps[k];
      s << "<tr>" << (k == 0 ? head : "<td></td><td></td><td></td>") << "<td>"
        << HtmlEscape(st.String("higher")) << " &gt; " << HtmlEscape(st.String("lower"))
        << "</td><td>" << Fmt(OptNumber(st, "fraction").value_or(NAN) * 100.0, "%.0f %%")
        << "</td><td>" << Fmt(OptNumber(st, "mean_difference_mm"), "%+.3f") << "</td><td>"
        << Fmt(OptNumber(st, "t"), "%.2f") << "</td><td>" << Fmt(OptNumber(st, "p_value"), "%.3g")
        << "</td><td>" << Fmt(OptNumber(st, "wilcoxon_p_value"), "%.3g") << "</td></tr>\n";
    }
  }
  return s.str() + "</table>\n";
}

std::string TrialTable(const JsonFields& doc) {
  std::ostringstream s;
  s << "<table><tr><th>geometry</th><th>mode</th><th>trial</th><th>operator</th>"
       "<th>mean (mm)</th><th>SD (mm)</th><th>min (mm)</th><th>max (mm)</th>"
       "<th>paper (mm)</th></tr>\n";
  for (const JsonFields& t : doc.Objects("trials")) {
    const auto trial =
        t.Integer("trial", std::numeric_limits<int>::min(), std::numeric_limits<int>::max());
    s << "<tr><td>" << HtmlEscape(t.String("geometry")) << "</td><td>"
      << HtmlEscape(t.String("mode")) << "</td><td>" << trial << "</td><td>"
      << HtmlEscape(t.String("operator")) << "</td><td>" << Fmt(OptNumber(t, "mean_rms_mm"))
      << "</td><td>" << Fmt(OptNumber(t, "sd_rms_mm")) << "</td><td>"
      << Fmt(OptNumber(t, "min_rms_mm")) << "</td><td>" << Fmt(OptNumber(t, "max_rms_mm"))
      << "</td><td>" << Fmt(OptNumber(t, "paper_rms_mm")) << "</td></tr>\n";
  }
  return s.str() + "</table>\n";
}

}  // namespace

std::string StudyForestPlotSvg(const std::string& study_json, const std::string& source_name) {
  const json doc = ParseExternalJson<json>(study_json, source_name);
  return ForestSvg(ReadCells(JsonFields(doc, source_name)));
}

fs::path WriteStudyReport(const fs::path& dir) {
  const fs::path in = dir / "study.json";
  ATC_THROW_UNLESS(fs::exists(in), in.string() << ": not found (run atc study first)");
  const std::string src = in.string();
  const json study = ParseExternalJson<json>(ReadFileToString(in), src);
  const JsonFields doc(study, src);
  const std::vector<Cell> cells = ReadCells(doc);
  // The title: the config's name, "study" for a config without one.
  std::string name = "study";
  if (doc.HasValue("config") && doc.Value("config").is_object())
    name = doc.Object("config").String("name", name);
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>Study "
       << HtmlEscape(name)
       << "</title>\n<style>body{font-family:sans-serif;max-width:60em;margin:"
          "2em auto;padding:0 1em}table{border-collapse:collapse;margin:1em 0}td,th{border:1px "
          "solid #ccc;padding:2px 6px;text-align:right}th{background:#f4f4f4}</style>\n"
          "</head><body>\n<h1>Study "
       << HtmlEscape(name) << "</h1>\n<p>Each replicate is the whole experiment with its own "
       << "seeds (replicate-&lt;k&gt;/results.json); a replicate's mean is the mean &#948;rms "
          "over its trials. Intervals: Student t, 95 %, over the replicates (study) and over "
          "the paper's three trials (Tables 1 and 2).</p>\n<h2>Mean &#948;rms per mode</h2>\n"
       << CellTable(cells) << ForestSvg(cells)
       << "<h2>Ordering PCM &gt; EM &gt; SM</h2>\n<p>Per step a paired comparison of the "
          "replicate means (the modes of a replicate see the same operators).</p>\n"
       << OrderingTable(doc) << "<h2>Per trial (per user) across the replicates</h2>\n"
       << TrialTable(doc) << "</body></html>\n";
  const fs::path out = dir / "study.html";
  WriteFileAtomically(out, html.str());
  return out;
}

}  // namespace atc::reports
