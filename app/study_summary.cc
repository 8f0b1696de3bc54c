#include "study_summary.h"

#include <cstdio>
#include <optional>

#ifdef ATC_HAVE_REPORTS
#include "atc/reports/study_report.h"
#endif

namespace atc::app {
namespace {

std::string Fixed(const std::optional<double>& v) {
  if (!v) return "-";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", *v);
  return buf;
}

void PrintSummary(const experiment::StudySummary& s) {
  std::printf("%-12s %-4s %8s %8s %17s %8s %17s %7s\n", "geometry", "mode", "mean_mm", "sd_mm",
              "ci95_mm", "paper_mm", "paper_ci95_mm", "within");
  for (const auto& c : s.cells) {
    const std::string ci = "[" + Fixed(c.ci95_low_mm) + ", " + Fixed(c.ci95_high_mm) + "]";
    const std::string pci =
        "[" + Fixed(c.paper_ci95_low_mm) + ", " + Fixed(c.paper_ci95_high_mm) + "]";
    std::printf("%-12s %-4s %8.3f %8.3f %17s %8s %17s %7s\n", c.geometry.c_str(), c.mode.c_str(),
                c.mean_rms_mm, c.sd_rms_mm, ci.c_str(), Fixed(c.paper_mean_mm).c_str(), pci.c_str(),
                Fixed(c.within_0_05_fraction).c_str());
  }
  for (const auto& o : s.orderings) {
    std::printf("%s: %s in %.0f %% of %d replicates", o.geometry.c_str(), o.order.c_str(),
                100.0 * o.fraction, o.replicates);
    for (const auto& st : o.steps)
      std::printf("; %s-%s %+.3f mm (paired t p = %.3g)", st.higher.c_str(), st.lower.c_str(),
                  st.mean_difference_mm, st.p_value);
    std::printf("\n");
  }
}

}  // namespace

void FinishStudy(const experiment::StudySummary& summary, const std::string& out_dir,
                 bool no_report) {
  PrintSummary(summary);
#ifdef ATC_HAVE_REPORTS
  if (!no_report) {
    const auto page = reports::WriteStudyReport(out_dir);
    std::printf("report: %s\n", page.string().c_str());
  }
#else
  (void)out_dir;
  (void)no_report;
#endif
}

}  // namespace atc::app
