// atc fit-operators CONFIG --fields P.F,... --table 1|2|both --out DIR
// [--replicates R] [--max-evaluations N] [--initial-step S] [--jobs J]
// [--no-prediction] [--reference DIR]: fits operator-profile fields to the
// paper's table(s) by a bounded Nelder-Mead simplex with common random numbers
// (experiment/operator_fit.h); DIR/fit.json, DIR/fitted-config.json.
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "atc/common/error.h"
#include "atc/experiment/experiment.h"
#include "atc/experiment/operator_fit.h"
#include "atc/experiment/runner.h"

#include "command.h"

namespace atc::app {
namespace {

struct FitArgs {
  std::string config;
  std::vector<std::string> fields;
  std::string table;
  std::string out;
  int replicates = 1;
  int max_evaluations = 40;
  double initial_step = 0.1;
  double x_tolerance = experiment::OperatorFitOptions{}.x_tolerance;
  double f_tolerance = experiment::OperatorFitOptions{}.f_tolerance;
  int jobs = 0;  ///< 0: the number of cores.
  bool no_prediction = false;
  std::string reference_dir;
};

std::string Values(const std::vector<double>& v) {
  std::ostringstream out;
  for (std::size_t i = 0; i < v.size(); ++i) out << (i ? ", " : "") << v[i];
  return out.str();
}

void PrintCells(const char* title, const std::vector<experiment::FitCell>& cells) {
  std::printf("%s\n", title);
  for (const auto& c : cells) {
    std::printf("  %-12s %-4s simulated %.3f mm  paper %.3f mm  difference %+.3f mm\n",
                c.geometry.c_str(), c.mode.c_str(), c.simulated_mean_mm, c.paper_mean_mm,
                c.simulated_mean_mm - c.paper_mean_mm);
  }
}

void RunFitCommand(const FitArgs& args) {
  const experiment::ExperimentConfig config = experiment::LoadExperimentConfig(args.config);
  experiment::OperatorFitOptions options;
  options.fields = args.fields;
  options.table = args.table;
  options.replicates = args.replicates;
  options.max_evaluations = args.max_evaluations;
  options.initial_step = args.initial_step;
  options.x_tolerance = args.x_tolerance;
  options.f_tolerance = args.f_tolerance;
  options.jobs = args.jobs;
  options.predict = !args.no_prediction;
  options.reference_dir = args.reference_dir;
  options.Validate();
  // Field names are checked before the first trial runs.
  experiment::ParseFitParameters(config, options.fields);
  std::fprintf(stderr,
               "fit-operators '%s': %zu fields, table %s, %d replicates, at most %d evaluations "
               "on up to %d jobs -> %s\n",
               config.name.c_str(), options.fields.size(), options.table.c_str(),
               options.replicates, options.max_evaluations, experiment::ResolveJobs(options.jobs),
               args.out.c_str());
  const auto result = experiment::RunOperatorFit(
      config, options, args.out, [](int index, const experiment::FitEvaluation& e, double best) {
        if (e.objective_mm2) {
          std::fprintf(stderr, "evaluation %d: [%s] objective %.6f mm^2 (best %.6f)\n", index,
                       Values(e.values).c_str(), *e.objective_mm2, best);
        } else {
          std::fprintf(stderr, "evaluation %d: [%s] unusable: %s\n", index,
                       Values(e.values).c_str(), e.error.c_str());
        }
      });
  const auto& start = result.evaluations.front();
  const auto& best = result.evaluations[static_cast<std::size_t>(result.best_evaluation)];
  std::printf("fit-operators: %zu evaluations (%s); objective %.6f -> %.6f mm^2\n",
              result.evaluations.size(), result.stop_reason.c_str(), *start.objective_mm2,
              *best.objective_mm2);
  for (std::size_t i = 0; i < result.parameters.size(); ++i) {
    std::printf("  %s: %g -> %g\n", result.parameters[i].name.c_str(), start.values[i],
                best.values[i]);
  }
  PrintCells("fitted cells at the best point:", best.cells);
  if (result.prediction) {
    const std::string title = "held-out table " + result.prediction->table + " at the start:";
    PrintCells(title.c_str(), result.prediction->start_cells);
    PrintCells("  ... and at the fitted point:", result.prediction->best_cells);
  }
  std::printf("fit-operators: %s/fit.json, %s/fitted-config.json\n", args.out.c_str(),
              args.out.c_str());
}

void Setup(CLI::App& root) {
  auto args = std::make_shared<FitArgs>();
  CLI::App* cmd = root.add_subcommand(
      "fit-operators",
      "Fit operator-profile fields to the paper's Table 1, 2 or both (Nelder-Mead, common "
      "random numbers); fit.json and fitted-config.json");
  cmd->add_option("CONFIG", args->config,
                  "Experiment config (JSON), e.g. datasets/experiments/paper.json")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--fields", args->fields,
                  "Comma-separated PROFILE.FIELD[=LO:HI] of the config's operators, e.g. "
                  "novice_a.push_mm,experienced.stroke_spacing_mm=3.5:5")
      ->required()
      ->delimiter(',');
  cmd->add_option("--table", args->table, "Table fitted: 1 (cuboid), 2 (half sphere) or both")
      ->required()
      ->check(CLI::IsMember({"1", "2", "both"}));
  cmd->add_option("--out", args->out,
                  "Output directory (fit.json, fitted-config.json, best/, prediction/)")
      ->required();
  cmd->add_option("--replicates", args->replicates,
                  "Replicates per evaluation, the same seeds at every point (replicate 0: the "
                  "config's seed); default 1")
      ->check(CLI::Range(1, experiment::OperatorFitOptions::kMaxReplicates));
  cmd->add_option("--max-evaluations", args->max_evaluations,
                  "Simulated experiments at most, the start included; default 40")
      ->check(CLI::Range(1, experiment::OperatorFitOptions::kMaxEvaluations));
  cmd->add_option("--initial-step", args->initial_step,
                  "Initial simplex step as a fraction of each start value; default 0.1")
      ->check(CLI::Range(1e-6, 1.0));
  cmd->add_option("--x-tolerance", args->x_tolerance,
                  "Converged when every simplex vertex is within this fraction of each field's "
                  "box of the best one ...")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--f-tolerance", args->f_tolerance,
                  "... and within this much (mm^2) of its objective")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--jobs", args->jobs,
                  "Trials run at once (threads); default: the number of cores. Results do not "
                  "depend on it")
      ->check(CLI::Range(1, experiment::RunnerOptions::kMaxJobs));
  cmd->add_flag("--no-prediction", args->no_prediction,
                "Do not run the held-out table after a fit of table 1 or 2");
  cmd->add_option("--reference", args->reference_dir,
                  "Folder with reference tables (table1_cuboid.csv, table2_half_sphere.csv); "
                  "default: the paper's, compiled in");
  cmd->callback([args] { RunFitCommand(*args); });
}

[[maybe_unused]] const bool kRegistered = RegisterCommand(&Setup);

}  // namespace
}  // namespace atc::app
