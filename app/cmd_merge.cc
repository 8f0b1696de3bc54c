// atc merge DIR... --out DIR [--no-report]: the shard directories of one
// experiment (atc experiment --shard K/N, e.g. the tasks of a Slurm job array)
// combined into the results.json one run writes, then the tables and the
// report as atc experiment prints and writes them; the shard directories of
// one study (atc study --shard K/N) into its replicates and study.json.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "atc/experiment/runner.h"
#include "atc/experiment/study.h"

#include "command.h"
#include "experiment_summary.h"
#include "study_summary.h"

namespace atc::app {
namespace {

struct MergeArgs {
  std::vector<std::string> dirs;
  std::string out;
  bool no_report = false;
  std::string reference_dir;
};

void RunMergeCommand(const MergeArgs& args) {
  std::vector<std::filesystem::path> dirs(args.dirs.begin(), args.dirs.end());
  if (experiment::AreStudyShards(dirs)) {
    const experiment::StudyMergeResult merged =
        experiment::MergeStudyShards(dirs, args.out, args.reference_dir);
    std::size_t trials = 0;
    for (const auto& r : merged.replicates) trials += r.size();
    std::fprintf(stderr, "merged %d study shard(s), %zu replicates, %zu trials -> %s\n",
                 merged.split.count, merged.replicates.size(), trials, args.out.c_str());
    FinishStudy(merged.summary, args.out, args.no_report);
    return;
  }
  const experiment::MergeResult merged = experiment::MergeShards(dirs, args.out);
  std::fprintf(stderr, "merged %d shard(s), %zu trials -> %s\n", merged.split.count,
               merged.trials.size(), args.out.c_str());
  FinishExperiment(merged.trials, args.out, args.reference_dir, args.no_report);
}

void Setup(CLI::App& root) {
  auto args = std::make_shared<MergeArgs>();
  CLI::App* cmd = root.add_subcommand("merge",
                                      "Combine the shard directories of atc experiment --shard (or "
                                      "atc study --shard) into one run");
  cmd->add_option("DIR", args->dirs, "Shard directories: every shard K/N of one split, once")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out", args->out, "Output directory (results.json, trials/, report)")
      ->required();
  cmd->add_flag("--no-report", args->no_report, "Do not write the report");
  cmd->add_option("--reference", args->reference_dir,
                  "Folder with reference tables (table1_cuboid.csv, table2_half_sphere.csv); "
                  "default: the paper's, compiled in");
  cmd->callback([args] { RunMergeCommand(*args); });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
