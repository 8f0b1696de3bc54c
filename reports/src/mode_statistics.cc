#include "atc/reports/mode_statistics.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "atc/common/file_io.h"
#include "atc/reports/modes.h"

#include "encoding.h"

namespace atc::reports {
namespace {

constexpr const char* kMetrics[] = {"rms_mm", "min_mm", "max_mm"};

double Metric(const TrialResult& t, const std::string& metric) {
  if (metric == "rms_mm") return t.rms_mm;
  if (metric == "min_mm") return t.min_mm;
  return t.max_mm;
}

// The metric's name as the paper writes it (HTML, Markdown, LaTeX).
std::string MetricHtml(const std::string& m) {
  return m == "rms_mm" ? "&delta;<sub>rms</sub>"
                       : (m == "min_mm" ? "&delta;<sub>min</sub>" : "&delta;<sub>max</sub>");
}
std::string MetricLatex(const std::string& m) {
  return m == "rms_mm" ? "$\\delta_\\mathrm{rms}$"
                       : (m == "min_mm" ? "$\\delta_\\mathrm{min}$" : "$\\delta_\\mathrm{max}$");
}
std::string MetricText(const std::string& m) {
  return m == "rms_mm" ? "delta_rms" : (m == "min_mm" ? "delta_min" : "delta_max");
}

// A number for a table: empty for NaN (undefined), fixed digits otherwise;
// p values below 1e-4 in scientific notation.
std::string Num(double v, int digits) {
  if (std::isnan(v)) return "";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}
std::string P(double p) {
  if (std::isnan(p)) return "";
  char buf[64];
  std::snprintf(buf, sizeof(buf), p < 1e-4 ? "%.2e" : "%.4f", p);
  return buf;
}
std::string Full(double v) {
  if (std::isnan(v)) return "";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}
std::string Dash(const std::string& s) { return s.empty() ? "-" : s; }

std::set<std::string> Geometries(const ModeStatistics& s) {
  std::set<std::string> g;
  for (const auto& r : s.summaries) g.insert(r.geometry);
  return g;
}

}  // namespace

ModeStatistics ComputeModeStatistics(const RunResults& run) {
  ModeStatistics out;
  std::set<std::string> geometries;
  for (const auto& t : run.trials) geometries.insert(t.geometry);
  for (const std::string& g : geometries) {
    // trial number -> trial, per mode.
    std::map<std::string, std::map<int, const TrialResult*>> by_mode;
    for (const TrialResult* t : run.Trials(g)) by_mode[t->mode][t->trial] = t;
    for (const std::string metric : kMetrics) {
      for (const ReportMode& m : kReportModes) {
        const std::string mode = m.name;
        const auto it = by_mode.find(mode);
        if (it == by_mode.end()) continue;
        std::vector<double> v;
        for (const auto& [trial, t] : it->second) v.push_back(Metric(*t, metric));
        out.summaries.push_back({g, metric, mode, eval::Summarize(v)});
      }
      // Every pair A - B with A before B in kReportModes: the paper's PCM-EM,
      // PCM-SM, EM-SM and, in a run with SAM trials, PCM-SAM, EM-SAM, SM-SAM.
      for (std::size_t a = 0; a < kReportModes.size(); ++a) {
        for (std::size_t b = a + 1; b < kReportModes.size(); ++b) {
          const auto ia = by_mode.find(kReportModes[a].name);
          const auto ib = by_mode.find(kReportModes[b].name);
          if (ia == by_mode.end() || ib == by_mode.end()) continue;
          std::vector<double> va;
          std::vector<double> vb;
          for (const auto& [trial, t] : ia->second) {
            const auto j = ib->second.find(trial);
            if (j == ib->second.end()) continue;
            va.push_back(Metric(*t, metric));
            vb.push_back(Metric(*j->second, metric));
          }
          if (va.empty()) continue;
          out.pairs.push_back(
              {g, metric, kReportModes[a].name, kReportModes[b].name, eval::ComparePaired(va, vb)});
        }
      }
    }
  }
  return out;
}

std::string ModeStatisticsMarkdown(const ModeStatistics& s) {
  std::ostringstream m;
  m << "# Statistics across trials (users x trials)\n\n"
    << "Per mode: mean, sample SD and Student-t 95 % interval of the mean over trials. Paired: "
       "differences A - B over the trials both modes have (same trial number), paired t test "
       "and Wilcoxon signed-rank test, two-sided p (W = sum of ranks of positive differences; "
       "exact below 50 pairs without ties or zeros, else normal approximation). mm.\n";
  for (const std::string& g : Geometries(s)) {
    m << "\n## " << g
      << "\n\n| metric | mode | n | mean | SD | 95 % CI |\n|---|---|---:|---:|---:|---|\n";
    for (const auto& r : s.summaries) {
      if (r.geometry != g) continue;
      const auto& x = r.summary;
      m << "| " << MetricText(r.metric) << " | " << r.mode << " | " << x.n << " | "
        << Num(x.mean, 4) << " | " << Dash(Num(x.sd, 4)) << " | "
        << (std::isnan(x.sd) ? std::string("-")
                             : "[" + Num(x.ci95_low, 4) + ", " + Num(x.ci95_high, 4) + "]")
        << " |\n";
    }
    m << "\n| metric | A - B | pairs | mean difference | t | p (t) | W | p (Wilcoxon) |\n"
         "|---|---|---:|---:|---:|---:|---:|---:|\n";
    for (const auto& r : s.pairs) {
      if (r.geometry != g) continue;
      const auto& c = r.comparison;
      m << "| " << MetricText(r.metric) << " | " << r.mode_a << " - " << r.mode_b << " | " << c.n
        << " | " << Num(c.mean_difference, 4) << " | " << Dash(Num(c.t, 3)) << " | "
        << Dash(P(c.t_p_value)) << " | " << Num(c.wilcoxon_w, 1) << " | "
        << Dash(P(c.wilcoxon_p_value)) << " |\n";
    }
  }
  return m.str();
}

std::string ModeStatisticsCsv(const ModeStatistics& s) {
  std::ostringstream c;
  c << "kind,geometry,metric,mode,mode_b,n,mean,sd,ci95_low,ci95_high,mean_difference,t,"
       "t_p_value,wilcoxon_w,wilcoxon_p_value\n";
  for (const auto& r : s.summaries) {
    const auto& x = r.summary;
    c << "summary," << r.geometry << "," << r.metric << "," << r.mode << ",," << x.n << ","
      << Full(x.mean) << "," << Full(x.sd) << "," << Full(x.ci95_low) << "," << Full(x.ci95_high)
      << ",,,,,\n";
  }
  for (const auto& r : s.pairs) {
    const auto& x = r.comparison;
    c << "paired," << r.geometry << "," << r.metric << "," << r.mode_a << "," << r.mode_b << ","
      << x.n << ",,,,," << Full(x.mean_difference) << "," << Full(x.t) << "," << Full(x.t_p_value)
      << "," << Full(x.wilcoxon_w) << "," << Full(x.wilcoxon_p_value) << "\n";
  }
  return c.str();
}

std::string ModeStatisticsLatex(const ModeStatistics& s) {
  std::ostringstream t;
  t << "% Needs \\usepackage{booktabs}.\n\\begin{table}\n\\centering\n"
    << "\\caption{Per mode: mean, SD and 95\\,\\% CI over trials; paired A $-$ B: t test and "
       "Wilcoxon signed-rank test (two-sided p). mm.}\n\\label{tab:atc-mode-statistics}\n"
    << "\\begin{tabular}{llrrrl}\n\\toprule\nGeometry & Metric, mode & $n$ & Mean & SD & "
       "95\\,\\% CI \\\\\n\\midrule\n";
  for (const auto& r : s.summaries) {
    const auto& x = r.summary;
    t << r.geometry.substr(0, r.geometry.find('_')) << " & " << MetricLatex(r.metric) << " "
      << r.mode << " & " << x.n << " & " << Num(x.mean, 3) << " & " << Dash(Num(x.sd, 3)) << " & "
      << (std::isnan(x.sd) ? std::string("--")
                           : "[" + Num(x.ci95_low, 3) + ", " + Num(x.ci95_high, 3) + "]")
      << " \\\\\n";
  }
  t << "\\midrule\nGeometry & Metric, A $-$ B & pairs & Mean diff. & $t$ ($p$) & $W$ ($p$) "
       "\\\\\n\\midrule\n";
  for (const auto& r : s.pairs) {
    const auto& c = r.comparison;
    t << r.geometry.substr(0, r.geometry.find('_')) << " & " << MetricLatex(r.metric) << " "
      << r.mode_a << "$-$" << r.mode_b << " & " << c.n << " & " << Num(c.mean_difference, 3)
      << " & " << Dash(Num(c.t, 2)) << " (" << Dash(P(c.t_p_value)) << ") & "
      << Num(c.wilcoxon_w, 1) << " (" << Dash(P(c.wilcoxon_p_value)) << ") \\\\\n";
  }
  t << "\\bottomrule\n\\end{tabular}\n\\end{table}\n";
  return t.str();
}

std::string ModeStatisticsHtml(const ModeStatistics& s) {
  using internal::HtmlEscape;
  std::ostringstream h;
  h << "<h2 id=\"statistics\">Statistics across trials and users</h2>\n"
    << "<p class=\"note\">Per mode: mean, sample SD and Student-t 95&nbsp;% interval of the "
       "mean over the trials (a study's users &times; trials). Paired A &minus; B: the trials "
       "both modes have (same trial number), paired t test and Wilcoxon signed-rank test, "
       "two-sided p; W is the sum of the ranks of the positive differences (exact p below 50 "
       "pairs without ties or zeros, else the normal approximation with tie correction). Also "
       "in statistics.md, statistics.csv and statistics.tex.</p>\n";
  for (const std::string& g : Geometries(s)) {
    h << "<table class=\"summary\"><caption>Per mode (" << HtmlEscape(g)
      << ")</caption><thead><tr><th>metric</th><th>mode</th><th>n</th><th>mean</th><th>SD</th>"
         "<th>95&nbsp;% CI</th></tr></thead><tbody>\n";
    for (const auto& r : s.summaries) {
      if (r.geometry != g) continue;
      const auto& x = r.summary;
      h << "<tr><td>" << MetricHtml(r.metric) << "</td><td class=\"mode " << r.mode << "\">"
        << r.mode << "</td><td>" << x.n << "</td><td>" << Num(x.mean, 4) << "</td><td>"
        << Dash(Num(x.sd, 4)) << "</td><td>"
        << (std::isnan(x.sd) ? std::string("&ndash;")
                             : "[" + Num(x.ci95_low, 4) + ", " + Num(x.ci95_high, 4) + "]")
        << "</td></tr>\n";
    }
    h << "</tbody></table>\n<table class=\"summary\"><caption>Paired comparisons (" << HtmlEscape(g)
      << ")</caption><thead><tr><th>metric</th><th>A &minus; B</th><th>pairs</th><th>mean "
         "difference</th><th>t</th><th>p (t)</th><th>W</th><th>p (Wilcoxon)</th></tr></thead>"
         "<tbody>\n";
    for (const auto& r : s.pairs) {
      if (r.geometry != g) continue;
      const auto& c = r.comparison;
      h << "<tr><td>" << MetricHtml(r.metric) << "</td><td>" << r.mode_a << " &minus; " << r.mode_b
        << "</td><td>" << c.n << "</td><td>" << Num(c.mean_difference, 4) << "</td><td>"
        << Dash(Num(c.t, 3)) << "</td><td>" << Dash(P(c.t_p_value)) << "</td><td>"
        << Num(c.wilcoxon_w, 1) << "</td><td>" << Dash(P(c.wilcoxon_p_value)) << "</td></tr>\n";
    }
    h << "</tbody></table>\n";
  }
  return h.str();
}

void WriteModeStatisticsFiles(const std::filesystem::path& dir, const ModeStatistics& s,
                              std::vector<std::filesystem::path>* written) {
  const std::pair<const char*, std::string> files[] = {{"statistics.md", ModeStatisticsMarkdown(s)},
                                                       {"statistics.csv", ModeStatisticsCsv(s)},
                                                       {"statistics.tex", ModeStatisticsLatex(s)}};
  for (const auto& [name, text] : files) {
    WriteFileAtomically(dir / name, text);
    written->push_back(dir / name);
  }
}

}  // namespace atc::reports
