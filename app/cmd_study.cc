// atc study CONFIG --replicates N --out DIR [--jobs J] [--resume]: N
// independent replicates of the whole simulated experiment, every trial of
// every replicate on one pool of J threads; DIR/replicate-<k>/ as `atc
// experiment` writes a run, DIR/study.json the summary, DIR/study.html the
// report. Ctrl-C keeps the finished trials; --resume runs the others.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "atc/common/error.h"
#include "atc/experiment/experiment.h"
#include "atc/experiment/runner.h"
#include "atc/experiment/study.h"

#ifdef ATC_HAVE_REPORTS
#include "atc/reports/study_report.h"
#endif

#include "command.h"

namespace atc::app {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void OnStudySigint(int) { g_stop.store(true); }

struct StudyArgs {
  std::string config;
  std::string out;
  int replicates = 3;
  int jobs = 0;  ///< 0: the number of cores.
  bool resume = false;
  bool no_report = false;
  std::string reference_dir;
};

void PrintProgress(const experiment::RunProgress& p, std::chrono::steady_clock::time_point start) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const int ran = p.done - p.kept;
  char eta[32] = "?";
  if (ran > 0) std::snprintf(eta, sizeof(eta), "%.0f s", elapsed / ran * (p.total - p.done));
  std::fprintf(stderr, "\r%d/%d trials (%d kept), %d of %d jobs running, elapsed %.0f s, ETA %s   ",
               p.done, p.total, p.kept, p.running, p.jobs, elapsed, eta);
  std::fflush(stderr);
}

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

void RunStudyCommand(const StudyArgs& args) {
  const experiment::ExperimentConfig config = experiment::LoadExperimentConfig(args.config);
  experiment::StudyOptions options;
  options.replicates = args.replicates;
  options.runner.jobs = args.jobs;
  options.runner.resume = args.resume;
  options.Validate();
  const std::size_t total =
      experiment::EnumerateTrials(config).size() * static_cast<std::size_t>(args.replicates);
  std::fprintf(stderr, "study '%s': %d replicates, %zu trials on up to %d jobs -> %s\n",
               config.name.c_str(), args.replicates, total,
               experiment::ResolveJobs(options.runner.jobs), args.out.c_str());
  g_stop = false;
  std::signal(SIGINT, OnStudySigint);
  std::signal(SIGTERM, OnStudySigint);
  const auto start = std::chrono::steady_clock::now();
  const auto results = experiment::RunStudy(
      config, args.out, options, args.reference_dir,
      [start](const experiment::RunProgress& p) { PrintProgress(p, start); }, &g_stop);
  std::fprintf(stderr, "\n");
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  std::size_t finished = 0;
  for (const auto& r : results) finished += r.size();
  if (finished < total) {
    std::fprintf(stderr, "interrupted: %zu of %zu trials kept in %s; rerun with --resume\n",
                 finished, total, args.out.c_str());
    throw WorkFailed("interrupted");
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  PrintSummary(experiment::SummarizeStudy(
      config, results, experiment::LoadPaperTables(config.geometries, args.reference_dir)));
#ifdef ATC_HAVE_REPORTS
  if (!args.no_report) {
    const auto page = reports::WriteStudyReport(args.out);
    std::printf("report: %s\n", page.string().c_str());
  }
#endif
  std::printf("study: %s/study.json (%zu trials, wall time %.1f s)\n", args.out.c_str(), finished,
              wall);
}

void Setup(CLI::App& root) {
  auto args = std::make_shared<StudyArgs>();
  CLI::App* cmd = root.add_subcommand(
      "study",
      "Run N independent replicates of the experiment and compare their spread with "
      "the paper's (study.json, study.html)");
  cmd->add_option("CONFIG", args->config,
                  "Experiment config (JSON), e.g. datasets/experiments/paper.json")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--replicates", args->replicates,
                  "Independent replicates (seeds derived from the config's seed)")
      ->required()
      ->check(CLI::Range(2, experiment::StudyOptions::kMaxReplicates));
  cmd->add_option("--out", args->out, "Output directory (replicate-<k>/, study.json, study.html)")
      ->required();
  cmd->add_option("--jobs", args->jobs,
                  "Trials run at once across all replicates (threads); default: the number of "
                  "cores. Results do not depend on it")
      ->check(CLI::Range(1, experiment::RunnerOptions::kMaxJobs));
  cmd->add_flag("--resume", args->resume, "Keep the finished trials found in --out");
  cmd->add_flag("--no-report", args->no_report, "Do not write study.html");
  cmd->add_option("--reference", args->reference_dir,
                  "Folder with reference tables (table1_cuboid.csv, table2_half_sphere.csv); "
                  "default: the paper's, compiled in");
  cmd->callback([args] { RunStudyCommand(*args); });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
