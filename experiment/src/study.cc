// A study: replicates of the whole experiment run from one flat list of
// trials, and their summary in study.json. See study.h for the why.
#include "atc/experiment/study.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/common/version.h"
#include "atc/control/modes.h"
#include "atc/eval/statistics.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A study mean within this of the paper's mean counts as reproducing it (the
// band README.md and docs/experiment.md judge the shipped seed by).
constexpr double kPaperBandMm = 0.05;

// rms of (geometry, mode, trial) in one replicate. @throws when absent.
const TrialResult& FindTrial(const std::vector<TrialResult>& trials, const std::string& geometry,
                             const std::string& mode, int trial, int replicate) {
  const auto it = std::find_if(trials.begin(), trials.end(), [&](const TrialResult& r) {
    return r.geometry == geometry && r.mode == mode && r.trial == trial;
  });
  ATC_THROW_UNLESS(it != trials.end(), "study: replicate " << replicate << " lacks trial "
                                                           << geometry << " " << mode << " "
                                                           << trial);
  return *it;
}

StudyCell MakeCell(const ExperimentConfig& config,
                   const std::vector<std::vector<TrialResult>>& replicates,
                   const std::string& geometry, const std::string& mode,
                   const datasets::ReferenceTable* paper) {
  StudyCell c;
  c.geometry = geometry;
  c.mode = mode;
  for (std::size_t k = 0; k < replicates.size(); ++k) {
    double sum = 0.0;
    for (int t = 1; t <= config.trials; ++t) {
      const TrialResult& r = FindTrial(replicates[k], geometry, mode, t, static_cast<int>(k) + 1);
      sum += r.rms_mm;
      if (!r.fit.converged) ++c.unconverged_trials;
    }
    c.replicate_means_mm.push_back(sum / config.trials);
  }
  const eval::SampleSummary s = eval::Summarize(c.replicate_means_mm);
  c.mean_rms_mm = s.mean;
  c.sd_rms_mm = s.sd;
  c.ci95_low_mm = s.ci95_low;
  c.ci95_high_mm = s.ci95_high;
  std::vector<double> paper_rms;
  if (paper != nullptr) {
    for (const auto& row : paper->rows) {
      if (row.mode == mode) paper_rms.push_back(row.rms_mm);
    }
  }
  if (!paper_rms.empty()) {
    const eval::SampleSummary p = eval::Summarize(paper_rms);
    c.paper_mean_mm = p.mean;
    c.paper_ci95_low_mm = p.ci95_low;
    c.paper_ci95_high_mm = p.ci95_high;
    const auto within =
        std::count_if(c.replicate_means_mm.begin(), c.replicate_means_mm.end(),
                      [&](double m) { return std::abs(m - p.mean) <= kPaperBandMm; });
    c.within_0_05_fraction =
        static_cast<double>(within) / static_cast<double>(c.replicate_means_mm.size());
  }
  return c;
}

const StudyCell& FindCell(const std::vector<StudyCell>& cells, const std::string& geometry,
                          const std::string& mode) {
  return *std::find_if(cells.begin(), cells.end(), [&](const StudyCell& c) {
    return c.geometry == geometry && c.mode == mode;
  });
}

StudyOrdering MakeOrdering(const std::vector<StudyCell>& cells, const std::string& geometry,
                           const std::vector<std::string>& modes, int replicates) {
  StudyOrdering o;
  o.geometry = geometry;
  o.replicates = replicates;
  for (std::size_t i = 0; i < modes.size(); ++i) o.order += (i == 0 ? "" : " > ") + modes[i];
  int in_order = 0;
  for (int k = 0; k < replicates; ++k) {
    bool ok = true;
    for (std::size_t i = 0; i + 1 < modes.size(); ++i) {
      ok = ok && FindCell(cells, geometry, modes[i]).replicate_means_mm[k] >
                     FindCell(cells, geometry, modes[i + 1]).replicate_means_mm[k];
    }
    if (ok) ++in_order;
  }
  o.fraction = static_cast<double>(in_order) / replicates;
  for (std::size_t i = 0; i + 1 < modes.size(); ++i) {
    const auto& a = FindCell(cells, geometry, modes[i]).replicate_means_mm;
    const auto& b = FindCell(cells, geometry, modes[i + 1]).replicate_means_mm;
    OrderingStep s;
    s.higher = modes[i];
    s.lower = modes[i + 1];
    std::vector<double> d;
    int above = 0;
    for (std::size_t k = 0; k < a.size(); ++k) {
      d.push_back(a[k] - b[k]);
      if (a[k] > b[k]) ++above;
    }
    s.fraction = static_cast<double>(above) / replicates;
    const eval::SampleSummary ds = eval::Summarize(d);
    const eval::PairedComparison pc = eval::ComparePaired(a, b);
    s.mean_difference_mm = pc.mean_difference;
    s.sd_difference_mm = ds.sd;
    s.t = pc.t;
    s.df = pc.n - 1;
    s.p_value = pc.t_p_value;
    s.wilcoxon_p_value = pc.wilcoxon_p_value;
    o.steps.push_back(s);
  }
  return o;
}

StudyTrialSpread MakeSpread(const std::vector<std::vector<TrialResult>>& replicates,
                            const std::string& geometry, const std::string& mode, int trial,
                            const datasets::ReferenceTable* paper) {
  StudyTrialSpread s;
  s.geometry = geometry;
  s.mode = mode;
  s.trial = trial;
  for (std::size_t k = 0; k < replicates.size(); ++k) {
    const TrialResult& r = FindTrial(replicates[k], geometry, mode, trial, static_cast<int>(k) + 1);
    s.operator_name = r.operator_name;
    s.rms_mm.push_back(r.rms_mm);
  }
  const eval::SampleSummary sum = eval::Summarize(s.rms_mm);
  s.mean_rms_mm = sum.mean;
  s.sd_rms_mm = sum.sd;
  s.min_rms_mm = *std::min_element(s.rms_mm.begin(), s.rms_mm.end());
  s.max_rms_mm = *std::max_element(s.rms_mm.begin(), s.rms_mm.end());
  if (paper != nullptr) {
    if (const auto* row = paper->Find(trial, mode)) s.paper_rms_mm = row->rms_mm;
  }
  return s;
}

// A number, or null when it is not finite (a constant sample's t, say).
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json Num(const std::optional<double>& v) { return v ? Num(*v) : json(nullptr); }

json CellJson(const StudyCell& c) {
  return {{"geometry", c.geometry},
          {"mode", c.mode},
          {"replicate_means_mm", c.replicate_means_mm},
          {"mean_rms_mm", Num(c.mean_rms_mm)},
          {"sd_rms_mm", Num(c.sd_rms_mm)},
          {"ci95_low_mm", Num(c.ci95_low_mm)},
          {"ci95_high_mm", Num(c.ci95_high_mm)},
          {"paper_mean_mm", Num(c.paper_mean_mm)},
          {"paper_ci95_low_mm", Num(c.paper_ci95_low_mm)},
          {"paper_ci95_high_mm", Num(c.paper_ci95_high_mm)},
          {"within_0_05_fraction", Num(c.within_0_05_fraction)},
          {"unconverged_trials", c.unconverged_trials}};
}

json OrderingJson(const StudyOrdering& o) {
  json steps = json::array();
  for (const auto& s : o.steps) {
    steps.push_back({{"higher", s.higher},
                     {"lower", s.lower},
                     {"fraction", s.fraction},
                     {"mean_difference_mm", Num(s.mean_difference_mm)},
                     {"sd_difference_mm", Num(s.sd_difference_mm)},
                     {"t", Num(s.t)},
                     {"df", s.df},
                     {"p_value", Num(s.p_value)},
                     {"wilcoxon_p_value", Num(s.wilcoxon_p_value)}});
  }
  return {{"geometry", o.geometry},
          {"order", o.order},
          {"replicates", o.replicates},
          {"fraction", o.fraction},
          {"steps", steps}};
}

json SpreadJson(const StudyTrialSpread& s) {
  return {{"geometry", s.geometry},
          {"mode", s.mode},
          {"trial", s.trial},
          {"operator", s.operator_name},
          {"rms_mm", s.rms_mm},
          {"mean_rms_mm", Num(s.mean_rms_mm)},
          {"sd_rms_mm", Num(s.sd_rms_mm)},
          {"min_rms_mm", Num(s.min_rms_mm)},
          {"max_rms_mm", Num(s.max_rms_mm)},
          {"paper_rms_mm", Num(s.paper_rms_mm)}};
}

}  // namespace

void StudyOptions::Validate() const {
  ATC_THROW_UNLESS(replicates >= 2 && replicates <= kMaxReplicates,
                   "study: replicates = " << replicates << " out of [2, " << kMaxReplicates
                                          << "] (a sample SD needs two)");
  runner.Validate();
}

std::vector<std::string> ModesInPaperOrder(const ExperimentConfig& config) {
  // Tables 1 and 2 list the modes worst first.
  constexpr control::Mode kPaperOrder[] = {control::Mode::kPcm, control::Mode::kEm,
                                           control::Mode::kSm};
  std::vector<std::string> out;
  for (const control::Mode m : kPaperOrder) {
    if (std::find(config.modes.begin(), config.modes.end(), m) != config.modes.end()) {
      out.emplace_back(control::ToString(m));
    }
  }
  return out;
}

std::uint64_t ReplicateSeed(std::uint64_t config_seed, int replicate) {
  // SplitMix64 (Steele, Lea and Flood 2014) of the seed advanced k steps.
  std::uint64_t z = config_seed + 0x9e3779b97f4a7c15ull * static_cast<std::uint64_t>(replicate);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

ExperimentConfig ReplicateConfig(const ExperimentConfig& config, int replicate) {
  ExperimentConfig c = config;
  c.seed = ReplicateSeed(config.seed, replicate);
  return c;
}

fs::path ReplicateDir(const fs::path& study_dir, int replicate) {
  return study_dir / ("replicate-" + std::to_string(replicate));
}

std::map<std::string, datasets::ReferenceTable> LoadPaperTables(
    const std::vector<std::string>& geometries, const std::string& reference_dir) {
  std::map<std::string, datasets::ReferenceTable> out;
  for (const auto& g : geometries) {
    // The paper has tables of its foam blocks only: the osteotomy's cells
    // (Sec. 2.8.2) get no paper mean (SummarizeStudy).
    if (g != "cuboid" && g != "half_sphere") continue;
    out[g] = reference_dir.empty()
                 ? datasets::PaperReferenceTable(g)
                 : datasets::ReadReferenceTable(fs::path(reference_dir) /
                                                datasets::ReferenceTableFileName(g));
  }
  return out;
}

StudySummary SummarizeStudy(const ExperimentConfig& config,
                            const std::vector<std::vector<TrialResult>>& replicates,
                            const std::map<std::string, datasets::ReferenceTable>& paper) {
  ATC_THROW_UNLESS(replicates.size() >= 2,
                   "study: " << replicates.size() << " replicates; a summary needs at least 2");
  StudySummary out;
  out.replicates = static_cast<int>(replicates.size());
  // The ordering is the paper's claim about its three modes; SAM (its outlook,
  // no paper values) gets its cells and trials after them, outside the chain.
  const std::vector<std::string> modes = ModesInPaperOrder(config);
  std::vector<std::string> cell_modes = modes;
  if (std::find(config.modes.begin(), config.modes.end(), control::Mode::kSam) !=
      config.modes.end()) {
    cell_modes.emplace_back(control::ToString(control::Mode::kSam));
  }
  for (const auto& g : config.geometries) {
    const auto it = paper.find(g);
    const datasets::ReferenceTable* table = it == paper.end() ? nullptr : &it->second;
    for (const auto& m : cell_modes) out.cells.push_back(MakeCell(config, replicates, g, m, table));
    for (const auto& m : cell_modes) {
      for (int t = 1; t <= config.trials; ++t)
        out.trials.push_back(MakeSpread(replicates, g, m, t, table));
    }
    out.orderings.push_back(MakeOrdering(out.cells, g, modes, out.replicates));
  }
  return out;
}

void WriteStudy(const ExperimentConfig& config, const StudySummary& summary,
                const fs::path& out_dir) {
  json j;
  j["toolkit_version"] = kVersion;
  j["git_describe"] = kGitDescribe;
  j["config"] = json::parse(ExperimentConfigToJson(config));
  j["replicates"] = summary.replicates;
  j["replicate_seeds"] = json::array();
  j["replicate_dirs"] = json::array();
  for (int k = 1; k <= summary.replicates; ++k) {
    j["replicate_seeds"].push_back(ReplicateSeed(config.seed, k));
    j["replicate_dirs"].push_back(ReplicateDir("", k).string());
  }
  j["cells"] = json::array();
  for (const auto& c : summary.cells) j["cells"].push_back(CellJson(c));
  j["orderings"] = json::array();
  for (const auto& o : summary.orderings) j["orderings"].push_back(OrderingJson(o));
  j["trials"] = json::array();
  for (const auto& s : summary.trials) j["trials"].push_back(SpreadJson(s));
  WriteFileAtomically(out_dir / "study.json", j.dump(2) + "\n");
}

std::vector<std::vector<TrialResult>> RunStudy(const ExperimentConfig& config,
                                               const fs::path& out_dir, const StudyOptions& options,
                                               const std::string& reference_dir,
                                               const RunProgressCallback& progress,
                                               std::atomic<bool>* stop) {
  config.Validate();
  options.Validate();
  // Read before any trial runs: a bad reference folder fails in a second, not after hours.
  const auto paper = LoadPaperTables(config.geometries, reference_dir);
  // Checked first: a refused resume leaves the directory as it was.
  PrepareStudyDirectory(config, out_dir, options);
  // A study.json of an earlier run must not outlive replicates about to change.
  std::error_code ec;
  fs::remove(out_dir / "study.json", ec);
  ATC_THROW_UNLESS(!ec, (out_dir / "study.json").string() << ": cannot remove: " << ec.message());
  const Shard& shard = options.runner.shard;
  const std::size_t per_replicate = EnumerateTrials(config).size();
  std::vector<RunSpec> runs;
  for (int k = 1; k <= options.replicates; ++k) {
    runs.push_back({ReplicateConfig(config, k), ReplicateDir(out_dir, k),
                    ReplicateShard(shard, k, per_replicate)});
  }
  RunnerOptions runner = options.runner;
  runner.shard = Shard{};  // Each run's slice is in its RunSpec.
  auto results = RunExperiments(runs, runner, progress, stop);
  bool complete = true;
  for (std::size_t k = 0; k < runs.size(); ++k)
    complete = complete && results[k].size() == ShardTrials(runs[k].config, runs[k].shard).size();
  // A shard's replicates are slices: the summary comes with MergeStudyShards.
  if (complete && shard.IsWhole())
    WriteStudy(config, SummarizeStudy(config, results, paper), out_dir);
  return results;
}

}  // namespace atc::experiment
