// Fitting operator-profile fields to the paper's tables; see operator_fit.h.
#include "atc/experiment/operator_fit.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/control/modes.h"
#include "atc/datasets/reference_tables.h"
#include "atc/eval/operator/operator_profile.h"
#include "atc/experiment/runner.h"
#include "atc/experiment/study.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;

const eval::OperatorProfileNumericField* FindNumericField(std::string_view key) {
  static const std::vector<eval::OperatorProfileNumericField> fields =
      eval::OperatorProfileNumericFields();
  for (const auto& f : fields) {
    if (f.key == key) return &f;
  }
  return nullptr;
}

std::string NumericFieldList() {
  std::string out;
  for (const auto& f : eval::OperatorProfileNumericFields())
    out += (out.empty() ? "" : ", ") + std::string(f.key);
  return out;
}

// The operators the trials use: trial i runs operators[(i - 1) % size].
std::size_t UsedOperators(const ExperimentConfig& config) {
  return std::min(config.operators.size(), static_cast<std::size_t>(std::max(config.trials, 0)));
}

std::string ProfileList(const ExperimentConfig& config) {
  std::vector<std::string> names;
  for (std::size_t i = 0; i < UsedOperators(config); ++i) {
    const auto& p = config.operators[i];
    if (std::find(names.begin(), names.end(), p.name) == names.end()) names.push_back(p.name);
  }
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// "LO:HI" -> (lo, hi); strict, whole-text decimal numbers.
std::pair<double, double> ParseBounds(const std::string& text, const std::string& spec) {
  const auto colon = text.find(':');
  ATC_THROW_UNLESS(colon != std::string::npos,
                   "fit-operators: field '" << spec << "': bounds must read LO:HI");
  auto number = [&](const std::string& t) {
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    ATC_THROW_UNLESS(
        !t.empty() && end == t.c_str() + t.size() && std::isfinite(v),
        "fit-operators: field '" << spec << "': bound '" << t << "' is not a finite number");
    return v;
  };
  return {number(text.substr(0, colon)), number(text.substr(colon + 1))};
}

// The search box of a field without user bounds: its valid range, open ends
// moved inside (a zero speed would make a trial last forever).
std::pair<double, double> DefaultBox(const eval::OperatorProfileNumericField& f) {
  const double inset = kOpenEndInset * (f.hi - f.lo);
  return {f.lo_closed ? f.lo : f.lo + inset, f.hi_closed ? f.hi : f.hi - inset};
}

bool InValidRange(const eval::OperatorProfileNumericField& f, double v) {
  return (f.lo_closed ? v >= f.lo : v > f.lo) && (f.hi_closed ? v <= f.hi : v < f.hi);
}

std::string RangeText(const eval::OperatorProfileNumericField& f) {
  std::ostringstream out;
  out << (f.lo_closed ? "[" : "(") << f.lo << ", " << f.hi << (f.hi_closed ? "]" : ")");
  return out.str();
}

FitParameter ParseOne(const ExperimentConfig& config, const std::string& spec) {
  const std::string where = "fit-operators: field '" + spec + "'";
  const auto eq = spec.find('=');
  const std::string name = spec.substr(0, eq);
  const auto dot = name.find('.');
  ATC_THROW_UNLESS(dot != std::string::npos && dot > 0 && dot + 1 < name.size(),
                   where << ": expected PROFILE.FIELD (e.g. novice_a.push_mm), optionally "
                            "=LO:HI");
  FitParameter p;
  p.name = name;
  p.profile = name.substr(0, dot);
  p.field = name.substr(dot + 1);
  const eval::OperatorProfile* first = nullptr;
  for (const auto& op : config.operators) {
    if (op.name != p.profile) continue;
    if (first == nullptr) first = &op;
    ATC_THROW_UNLESS(op == *first, where << ": the config has two different operators named '"
                                         << p.profile << "'; give them distinct names");
  }
  bool used = false;
  for (std::size_t i = 0; i < UsedOperators(config); ++i)
    used = used || config.operators[i].name == p.profile;
  ATC_THROW_UNLESS(used, where << ": unknown profile '" << p.profile
                               << "' (the operators of the config's trials: " << ProfileList(config)
                               << ")");
  const eval::OperatorProfileNumericField* f = FindNumericField(p.field);
  ATC_THROW_UNLESS(f != nullptr, where << ": unknown or non-numeric profile field '" << p.field
                                       << "' (numeric fields: " << NumericFieldList() << ")");
  p.start = first->*(f->member);
  std::tie(p.lower, p.upper) = DefaultBox(*f);
  if (eq != std::string::npos) {
    std::tie(p.lower, p.upper) = ParseBounds(spec.substr(eq + 1), spec);
    ATC_THROW_UNLESS(p.lower < p.upper,
                     where << ": bounds " << p.lower << ":" << p.upper << " are not LO < HI");
    ATC_THROW_UNLESS(InValidRange(*f, p.lower) && InValidRange(*f, p.upper),
                     where << ": bounds " << p.lower << ":" << p.upper
                           << " leave the field's valid range " << RangeText(*f));
  }
  ATC_THROW_UNLESS(p.start >= p.lower && p.start <= p.upper,
                   where << ": the config's value " << p.start << " is outside the bounds ["
                         << p.lower << ", " << p.upper << "]");
  return p;
}

// The config of fit replicate k (0-based) restricted to `geometries`.
ExperimentConfig RunConfig(const ExperimentConfig& config,
                           const std::vector<std::string>& geometries, std::uint64_t seed) {
  ExperimentConfig c = config;
  c.geometries = geometries;
  c.seed = seed;
  return c;
}

// Paper mean of each mode of `geometry`. @throws naming the table when a mode has no rows.
double PaperMean(const datasets::ReferenceTable& table, const std::string& mode) {
  double sum = 0.0;
  int n = 0;
  for (const auto& row : table.rows) {
    if (row.mode == mode) sum += row.rms_mm, ++n;
  }
  ATC_THROW_UNLESS(n > 0, table.source << ": no rows for mode " << mode);
  return sum / n;
}

// Runs `config` (its geometries) with every seed into dir/replicate-<k> and
// returns the cells, geometries as configured, modes in the paper's order.
std::vector<FitCell> RunCells(const ExperimentConfig& config,
                              const std::vector<std::uint64_t>& seeds,
                              const std::map<std::string, datasets::ReferenceTable>& paper,
                              int jobs, const fs::path& dir) {
  std::vector<RunSpec> runs;
  for (std::size_t k = 0; k < seeds.size(); ++k) {
    runs.push_back({RunConfig(config, config.geometries, seeds[k]),
                    ReplicateDir(dir, static_cast<int>(k)), Shard{}});
  }
  RunnerOptions runner;
  runner.jobs = jobs;
  const auto results = RunExperiments(runs, runner, nullptr, nullptr);
  std::vector<FitCell> cells;
  for (const auto& g : config.geometries) {
    for (const auto& m : ModesInPaperOrder(config)) {
      FitCell c;
      c.geometry = g;
      c.mode = m;
      c.paper_mean_mm = PaperMean(paper.at(g), m);
      for (const auto& trials : results) {
        double sum = 0.0;
        int n = 0;
        for (const auto& r : trials) {
          if (r.geometry != g || r.mode != m) continue;
          sum += r.rms_mm, ++n;
          if (!r.fit.converged) ++c.unconverged_trials;
        }
        ATC_THROW_UNLESS(n == config.trials, dir.string() << ": " << n << " trials of " << g << " "
                                                          << m << ", expected " << config.trials);
        c.replicate_means_mm.push_back(sum / n);
      }
      double total = 0.0;
      for (double v : c.replicate_means_mm) total += v;
      c.simulated_mean_mm = total / static_cast<double>(c.replicate_means_mm.size());
      cells.push_back(std::move(c));
    }
  }
  return cells;
}

void RemoveAll(const fs::path& dir) {
  std::error_code ec;
  fs::remove_all(dir, ec);
  ATC_THROW_UNLESS(!ec, dir.string() << ": cannot remove: " << ec.message());
}

// The initial simplex step of each parameter (OperatorFitOptions::initial_step).
std::vector<double> InitialSteps(const std::vector<FitParameter>& ps, double fraction) {
  std::vector<double> out;
  for (const auto& p : ps) {
    const double width = p.upper - p.lower;
    const double s = p.start != 0.0 ? fraction * std::abs(p.start) : fraction * width;
    out.push_back(std::min(s, 0.5 * width));
  }
  return out;
}

void WriteFittedConfig(const ExperimentConfig& fitted, const fs::path& out_dir) {
  WriteFileAtomically(out_dir / "fitted-config.json", ExperimentConfigToJson(fitted));
}

}  // namespace

std::vector<FitParameter> ParseFitParameters(const ExperimentConfig& config,
                                             const std::vector<std::string>& specs) {
  ATC_THROW_UNLESS(!specs.empty(), "fit-operators: no fields to fit");
  std::vector<FitParameter> out;
  std::set<std::string> seen;
  for (const auto& spec : specs) {
    FitParameter p = ParseOne(config, spec);
    ATC_THROW_UNLESS(seen.insert(p.name).second,
                     "fit-operators: field '" << p.name << "' is given twice");
    out.push_back(std::move(p));
  }
  return out;
}

ExperimentConfig ApplyFitValues(const ExperimentConfig& config,
                                const std::vector<FitParameter>& parameters,
                                const std::vector<double>& values) {
  ATC_THROW_UNLESS(
      values.size() == parameters.size(),
      "fit-operators: " << values.size() << " values for " << parameters.size() << " fields");
  ExperimentConfig c = config;
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    const auto* f = FindNumericField(parameters[i].field);
    ATC_THROW_UNLESS(f != nullptr, "fit-operators: unknown field '" << parameters[i].field << "'");
    for (auto& op : c.operators) {
      if (op.name == parameters[i].profile) op.*(f->member) = values[i];
    }
  }
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    for (const auto& op : c.operators) {
      if (op.name != parameters[i].profile) continue;
      try {
        op.Validate();
      } catch (const Error& e) {
        ATC_THROW_UNLESS(false, "fit-operators: field '" << parameters[i].name << "' = "
                                                         << values[i] << ": " << e.what());
      }
    }
  }
  return c;
}

std::vector<std::string> FitTableGeometries(std::string_view table) {
  if (table == "1") return {"cuboid"};
  if (table == "2") return {"half_sphere"};
  if (table == "both") return {"cuboid", "half_sphere"};
  ATC_THROW_UNLESS(false, "fit-operators: table '" << table << "': expected 1, 2 or both");
  return {};
}

std::vector<std::uint64_t> FitSeeds(std::uint64_t config_seed, int replicates) {
  std::vector<std::uint64_t> out{config_seed};
  for (int k = 1; k < replicates; ++k) out.push_back(ReplicateSeed(config_seed, k));
  return out;
}

double FitObjective(const std::vector<FitCell>& cells) {
  double sum = 0.0;
  for (const auto& c : cells) {
    const double d = c.simulated_mean_mm - c.paper_mean_mm;
    sum += d * d;
  }
  return sum;
}

void OperatorFitOptions::Validate() const {
  ATC_THROW_UNLESS(!fields.empty(), "fit-operators: field 'fields': no fields to fit");
  FitTableGeometries(table);
  ATC_THROW_UNLESS(replicates >= 1 && replicates <= kMaxReplicates,
                   "fit-operators: field 'replicates': expected 1.." << kMaxReplicates << ", got "
                                                                     << replicates);
  ATC_THROW_UNLESS(max_evaluations >= 1 && max_evaluations <= kMaxEvaluations,
                   "fit-operators: field 'max_evaluations': expected 1.."
                       << kMaxEvaluations << ", got " << max_evaluations);
  ATC_THROW_UNLESS(
      std::isfinite(initial_step) && initial_step > 0.0 && initial_step <= 1.0,
      "fit-operators: field 'initial_step': expected a number in (0, 1], got " << initial_step);
  ATC_THROW_UNLESS(
      std::isfinite(x_tolerance) && x_tolerance >= 0.0 && x_tolerance <= 1.0,
      "fit-operators: field 'x_tolerance': expected a number in [0, 1], got " << x_tolerance);
  ATC_THROW_UNLESS(std::isfinite(f_tolerance) && f_tolerance >= 0.0,
                   "fit-operators: field 'f_tolerance': expected a finite number >= 0 (mm^2), got "
                       << f_tolerance);
  ATC_THROW_UNLESS(
      jobs >= 0 && jobs <= RunnerOptions::kMaxJobs,
      "fit-operators: field 'jobs': expected 0.." << RunnerOptions::kMaxJobs << ", got " << jobs);
}

OperatorFitResult RunOperatorFit(const ExperimentConfig& config, const OperatorFitOptions& options,
                                 const fs::path& out_dir, const FitProgress& progress) {
  config.Validate();
  options.Validate();
  OperatorFitResult result;
  result.parameters = ParseFitParameters(config, options.fields);
  result.geometries = FitTableGeometries(options.table);
  result.seeds = FitSeeds(config.seed, options.replicates);
  result.fitted_config = config;
  std::vector<std::string> held_out;
  for (const auto& g : FitTableGeometries("both")) {
    if (std::find(result.geometries.begin(), result.geometries.end(), g) == result.geometries.end())
      held_out.push_back(g);
  }
  const bool predict = options.predict && !held_out.empty();
  std::vector<std::string> all = result.geometries;
  if (predict) all.insert(all.end(), held_out.begin(), held_out.end());
  // Read before any trial runs: a bad reference folder fails at once.
  const auto paper = LoadPaperTables(all, options.reference_dir);
  fs::create_directories(out_dir);
  const fs::path work = out_dir / "work", best_dir = out_dir / "best";
  RemoveAll(best_dir);
  RemoveAll(out_dir / "prediction");
  std::vector<double> start, lower, upper;
  for (const auto& p : result.parameters) {
    start.push_back(p.start);
    lower.push_back(p.lower);
    upper.push_back(p.upper);
  }
  const ExperimentConfig fit_config = RunConfig(config, result.geometries, config.seed);
  double best = std::numeric_limits<double>::infinity();
  const NelderMeadObjective objective = [&](const std::vector<double>& x) {
    FitEvaluation e;
    e.values = x;
    double value = std::numeric_limits<double>::infinity();
    ExperimentConfig c;
    try {
      c = ApplyFitValues(fit_config, result.parameters, x);
    } catch (const Error& err) {
      // An inconsistent profile is a point to avoid, not a failure.
      e.error = err.what();
    }
    if (e.error.empty()) {
      RemoveAll(work);
      e.cells = RunCells(c, result.seeds, paper, options.jobs, work);
      value = FitObjective(e.cells);
      e.objective_mm2 = value;
      if (value < best) {
        best = value;
        result.best_evaluation = static_cast<int>(result.evaluations.size());
        RemoveAll(best_dir);
        fs::rename(work, best_dir);
        result.fitted_config = ApplyFitValues(config, result.parameters, x);
        WriteFittedConfig(result.fitted_config, out_dir);
      }
    }
    result.evaluations.push_back(e);
    WriteFitJson(config, options, result, false, out_dir);
    if (progress) progress(static_cast<int>(result.evaluations.size()) - 1, e, best);
    return value;
  };
  NelderMeadOptions nm;
  nm.max_evaluations = options.max_evaluations;
  nm.x_tolerance = options.x_tolerance;
  nm.f_tolerance = options.f_tolerance;
  const NelderMeadResult r = MinimizeNelderMead(
      objective, start, lower, upper, InitialSteps(result.parameters, options.initial_step), nm);
  RemoveAll(work);
  result.stop_reason = r.stop_reason;
  result.converged = r.converged;
  ATC_THROW_UNLESS(r.best_evaluation == result.best_evaluation,
                   "fit-operators: internal error: best evaluation " << r.best_evaluation << " vs "
                                                                     << result.best_evaluation);
  if (predict) {
    FitPrediction pr;
    pr.table = held_out.front() == "cuboid" ? "1" : "2";
    pr.geometries = held_out;
    const fs::path dir = out_dir / "prediction";
    pr.start_cells = RunCells(RunConfig(config, held_out, config.seed), result.seeds, paper,
                              options.jobs, dir / "start");
    pr.best_cells = RunCells(RunConfig(result.fitted_config, held_out, config.seed), result.seeds,
                             paper, options.jobs, dir / "best");
    result.prediction = std::move(pr);
  }
  WriteFitJson(config, options, result, true, out_dir);
  return result;
}

}  // namespace atc::experiment
