// atc study CONFIG --replicates N --out DIR [--jobs J] [--shard K/N] [--resume]:
// N independent replicates of the whole simulated experiment, every trial of
// every replicate on one pool of J threads (or one slice of them, or over MPI
// ranks); DIR/replicate-<k>/ as `atc experiment` writes a run, DIR/study.json
// the summary, DIR/study.html the report. Ctrl-C keeps the finished trials;
// --resume runs the others.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "atc/experiment/experiment.h"
#include "atc/experiment/runner.h"
#include "atc/experiment/study.h"

#include "cli_checks.h"
#include "command.h"
#include "mpi_experiment.h"
#include "study_summary.h"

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
  std::string shard;  ///< "K/N"; empty: the whole study.
  std::string reference_dir;
};

// One line on stderr, rewritten in place: every job's trials summed (under
// mpirun, rank 0's line sums the ranks instead, see mpi_experiment.h).
void PrintProgress(const experiment::RunProgress& p, std::chrono::steady_clock::time_point start,
                   const std::string& prefix) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const int ran = p.done - p.kept;
  char eta[32] = "?";
  if (ran > 0) std::snprintf(eta, sizeof(eta), "%.0f s", elapsed / ran * (p.total - p.done));
  std::fprintf(stderr,
               "\r%s%d/%d trials (%d kept), %d of %d jobs running, elapsed %.0f s, ETA %s   ",
               prefix.c_str(), p.done, p.total, p.kept, p.running, p.jobs, elapsed, eta);
  std::fflush(stderr);
}

void RunStudyCommand(const StudyArgs& args) {
  const experiment::ExperimentConfig config = experiment::LoadExperimentConfig(args.config);
  experiment::StudyOptions options;
  options.replicates = args.replicates;
  options.runner.jobs = args.jobs;
  options.runner.resume = args.resume;
  if (!args.shard.empty()) options.runner.shard = experiment::ParseShard(args.shard);
  options.Validate();
  g_stop = false;
  std::signal(SIGINT, OnStudySigint);
  std::signal(SIGTERM, OnStudySigint);
  if (LauncherWorldSize() > 1) {
    // Under mpirun the ranks are the parallelism: one trial per rank unless --jobs says more.
    if (options.runner.jobs == 0) options.runner.jobs = 1;
    const auto merged = RunStudyOnRanks(config, args.out, options, args.reference_dir, &g_stop);
    if (merged) FinishStudy(merged->summary, args.out, args.no_report);
    return;
  }
  const experiment::Shard& shard = options.runner.shard;
  const std::size_t total = experiment::StudyShardTrials(config, args.replicates, shard).size();
  const std::string prefix = shard.IsWhole() ? "" : "shard " + experiment::ToString(shard) + " ";
  std::fprintf(stderr, "study '%s': %d replicates, %s%zu trials on up to %d jobs -> %s\n",
               config.name.c_str(), args.replicates, prefix.c_str(), total,
               experiment::ResolveJobs(options.runner.jobs), args.out.c_str());
  const auto start = std::chrono::steady_clock::now();
  const auto results = experiment::RunStudy(
      config, args.out, options, args.reference_dir,
      [start, &prefix](const experiment::RunProgress& p) { PrintProgress(p, start, prefix); },
      &g_stop);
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
  if (!shard.IsWhole()) {
    // A slice of the replicates has no summary: study.json comes with atc merge.
    std::printf(
        "study shard %s: %zu trials in %s; combine every shard with: atc merge DIR... "
        "--out DIR\n",
        experiment::ToString(shard).c_str(), finished, args.out.c_str());
    return;
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  FinishStudy(
      experiment::SummarizeStudy(
          config, results, experiment::LoadPaperTables(config.geometries, args.reference_dir)),
      args.out, args.no_report);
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
  cmd->add_option("--shard", args->shard,
                  "Run only the K-th of N slices of all replicates' trials (1 <= K <= N), e.g. "
                  "one Slurm array task; combine the shard directories with atc merge")
      ->check(ShardValidator());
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
