// fit.json of `atc fit-operators` (contract in README.md).
#include <nlohmann/json.hpp>

#include "atc/common/file_io.h"
#include "atc/common/version.h"
#include "atc/experiment/operator_fit.h"

namespace atc::experiment {
namespace {

using nlohmann::json;

json CellsJson(const std::vector<FitCell>& cells) {
  json out = json::array();
  for (const auto& c : cells) {
    out.push_back({{"geometry", c.geometry},
                   {"mode", c.mode},
                   {"simulated_mean_mm", c.simulated_mean_mm},
                   {"replicate_means_mm", c.replicate_means_mm},
                   {"paper_mean_mm", c.paper_mean_mm},
                   {"difference_mm", c.simulated_mean_mm - c.paper_mean_mm},
                   {"unconverged_trials", c.unconverged_trials}});
  }
  return out;
}

json PointJson(const OperatorFitResult& r, int index) {
  const FitEvaluation& e = r.evaluations[static_cast<std::size_t>(index)];
  json values = json::object();
  for (std::size_t i = 0; i < r.parameters.size(); ++i) values[r.parameters[i].name] = e.values[i];
  json j = {{"evaluation", index}, {"values", values}};
  j["objective_mm2"] = e.objective_mm2 ? json(*e.objective_mm2) : json(nullptr);
  if (!e.error.empty()) j["error"] = e.error;
  j["cells"] = CellsJson(e.cells);
  return j;
}

json FieldsJson(const OperatorFitResult& r) {
  json out = json::array();
  const auto& best =
      r.evaluations.empty() ? std::vector<double>{} : r.evaluations[r.best_evaluation].values;
  for (std::size_t i = 0; i < r.parameters.size(); ++i) {
    const FitParameter& p = r.parameters[i];
    json f = {{"name", p.name},   {"profile", p.profile}, {"field", p.field},
              {"lower", p.lower}, {"upper", p.upper},     {"start", p.start}};
    f["best"] = best.empty() ? json(nullptr) : json(best[i]);
    out.push_back(f);
  }
  return out;
}

json PredictionJson(const FitPrediction& p) {
  return {{"table", p.table},
          {"geometries", p.geometries},
          {"start_objective_mm2", FitObjective(p.start_cells)},
          {"best_objective_mm2", FitObjective(p.best_cells)},
          {"start_cells", CellsJson(p.start_cells)},
          {"best_cells", CellsJson(p.best_cells)},
          {"start_dir", "prediction/start"},
          {"best_dir", "prediction/best"}};
}

}  // namespace

void WriteFitJson(const ExperimentConfig& config, const OperatorFitOptions& options,
                  const OperatorFitResult& r, bool complete, const std::filesystem::path& out_dir) {
  json j;
  j["toolkit_version"] = kVersion;
  j["git_describe"] = kGitDescribe;
  j["complete"] = complete;
  j["config"] = json::parse(ExperimentConfigToJson(config));
  j["table"] = options.table;
  j["geometries"] = r.geometries;
  j["replicates"] = options.replicates;
  j["seeds"] = r.seeds;
  j["max_evaluations"] = options.max_evaluations;
  j["initial_step"] = options.initial_step;
  j["x_tolerance"] = options.x_tolerance;
  j["f_tolerance_mm2"] = options.f_tolerance;
  j["objective"] = "sum over cells of (simulated_mean_mm - paper_mean_mm)^2";
  j["fields"] = FieldsJson(r);
  j["evaluations"] = r.evaluations.size();
  j["objective_history_mm2"] = json::array();
  j["history"] = json::array();
  for (std::size_t k = 0; k < r.evaluations.size(); ++k) {
    const auto& o = r.evaluations[k].objective_mm2;
    j["objective_history_mm2"].push_back(o ? json(*o) : json(nullptr));
    j["history"].push_back(PointJson(r, static_cast<int>(k)));
  }
  if (!r.evaluations.empty()) {
    j["start"] = PointJson(r, 0);
    j["best"] = PointJson(r, r.best_evaluation);
    j["best"]["dir"] = "best";
  }
  j["stop_reason"] = complete ? json(r.stop_reason) : json(nullptr);
  j["converged"] = r.converged;
  j["prediction"] = r.prediction ? PredictionJson(*r.prediction) : json(nullptr);
  j["fitted_config"] = "fitted-config.json";
  WriteFileAtomically(out_dir / "fit.json", j.dump(2) + "\n");
}

}  // namespace atc::experiment
