// atc experiment CONFIG --out DIR [--jobs N] [--shard K/N] [--resume]: the
// whole simulated foam-block experiment (or one shard of it) on N threads,
// with a progress line, a summary table beside the paper's, and the report.
// Ctrl-C keeps the finished trials in DIR; --resume runs the others.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "atc/experiment/experiment.h"
#include "atc/experiment/runner.h"

#include "cli_checks.h"
#include "command.h"
#include "experiment_summary.h"
#include "mpi_experiment.h"

namespace atc::app {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void OnSigint(int) { g_stop.store(true); }

struct ExperimentArgs {
  std::string config;
  std::string out;
  bool resume = false;
  bool no_report = false;
  int jobs = 0;               ///< 0: the number of cores.
  std::string shard;          ///< "K/N"; empty: the whole experiment.
  std::string reference_dir;  ///< Empty: the tables compiled into atc_datasets.
};

// One line on stderr, rewritten in place: every job's trials summed. The ETA
// counts only the trials finished in this process (kept ones took no time).
class ProgressLine {
 public:
  explicit ProgressLine(std::string prefix) : prefix_(std::move(prefix)) {}
  void operator()(const experiment::RunProgress& p) {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const int ran = p.done - p.kept;
    const int width = 30;
    const int filled = p.total > 0 ? width * p.done / p.total : width;
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(width, '.');
    char eta[32] = "?";
    if (ran > 0) std::snprintf(eta, sizeof(eta), "%.0f s", elapsed / ran * (p.total - p.done));
    if (p.done == p.total) std::snprintf(eta, sizeof(eta), "0 s");
    std::string last;
    if (p.last != nullptr) {
      char buf[128];
      std::snprintf(buf, sizeof(buf), " (last: %s %s %d rms %.3f mm, %.1f s)",
                    p.last->geometry.c_str(), p.last->mode.c_str(), p.last->trial, p.last->rms_mm,
                    p.last->wall_time_s);
      last = buf;
    }
    std::fprintf(
        stderr,
        "\r%s[%s] %d/%d trials (%d kept), %d of %d jobs running, elapsed %.0f s, ETA %s%s   ",
        prefix_.c_str(), bar.c_str(), p.done, p.total, p.kept, p.running, p.jobs, elapsed, eta,
        last.c_str());
    std::fflush(stderr);
  }

 private:
  std::string prefix_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

void RunExperimentCommand(const ExperimentArgs& args) {
  const experiment::ExperimentConfig config = experiment::LoadExperimentConfig(args.config);
  experiment::RunnerOptions options;
  options.jobs = args.jobs;
  options.resume = args.resume;
  if (!args.shard.empty()) options.shard = experiment::ParseShard(args.shard);
  options.Validate();
  if (LauncherWorldSize() > 1) {
    // Under mpirun the ranks are the parallelism: one trial per rank unless --jobs says more.
    if (options.jobs == 0) options.jobs = 1;
    g_stop = false;
    std::signal(SIGINT, OnSigint);
    std::signal(SIGTERM, OnSigint);
    const auto merged = RunExperimentOnRanks(config, args.out, options, &g_stop);
    if (merged) FinishExperiment(*merged, args.out, args.reference_dir, args.no_report);
    return;
  }
  const std::size_t total = experiment::ShardTrials(config, options.shard).size();
  const std::string prefix =
      options.shard.IsWhole() ? "" : "shard " + experiment::ToString(options.shard) + " ";
  std::fprintf(stderr, "experiment '%s': %s%zu trials on up to %d jobs -> %s\n",
               config.name.c_str(), prefix.c_str(), total, experiment::ResolveJobs(options.jobs),
               args.out.c_str());
  g_stop = false;
  std::signal(SIGINT, OnSigint);
  std::signal(SIGTERM, OnSigint);
  ProgressLine line(prefix);
  const auto results = experiment::RunExperiment(
      config, args.out, options, [&line](const experiment::RunProgress& p) { line(p); }, &g_stop);
  std::fprintf(stderr, "\n");
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (results.size() < total) {
    std::fprintf(stderr, "interrupted: %zu of %zu trials kept in %s; rerun with --resume\n",
                 results.size(), total, args.out.c_str());
    throw WorkFailed("interrupted");
  }
  if (!options.shard.IsWhole()) {
    // A slice's means are not the experiment's: tables and report come with atc merge.
    std::printf(
        "shard %s: %zu trials in %s; combine every shard with: atc merge DIR... --out DIR\n",
        experiment::ToString(options.shard).c_str(), results.size(), args.out.c_str());
    return;
  }
  FinishExperiment(results, args.out, args.reference_dir, args.no_report);
}

void Setup(CLI::App& root) {
  auto args = std::make_shared<ExperimentArgs>();
  CLI::App* cmd = root.add_subcommand(
      "experiment", "Run the simulated foam-block experiment (PCM/EM/SM, Tables 1 and 2)");
  cmd->add_option("CONFIG", args->config,
                  "Experiment config (JSON), e.g. "
                  "datasets/experiments/paper.json")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "Output directory (results.json, trials/, report)")
      ->required();
  cmd->add_flag("--resume", args->resume, "Keep the finished trials found in --out");
  cmd->add_flag("--no-report", args->no_report, "Do not write the report");
  cmd->add_option("--jobs", args->jobs,
                  "Trials run at once (threads); default: the number of cores. Results do not "
                  "depend on it")
      ->check(CLI::Range(1, experiment::RunnerOptions::kMaxJobs));
  cmd->add_option("--shard", args->shard,
                  "Run only the K-th of N slices of the trials (1 <= K <= N), e.g. one Slurm "
                  "array task; combine the shard directories with atc merge")
      ->check(ShardValidator());
  cmd->add_option("--reference", args->reference_dir,
                  "Folder with reference tables (table1_cuboid.csv, table2_half_sphere.csv); "
                  "default: the paper's, compiled in");
  cmd->callback([args] { RunExperimentCommand(*args); });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
