#pragma once
// The small experiments of the command-line tests (`atc experiment`, `atc
// study`, under mpirun or not): a config that runs in seconds, and the
// reading of what the runs wrote.

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace atc::testing {

/// An experiment config as JSON text: `trials` trials of each geometry and
/// mode on a coarse block (0.2 mm), 200 points a trial and a 250 Hz loop.
std::string TinyExperimentConfig(const std::string& name,
                                 const std::vector<std::string>& geometries,
                                 const std::vector<std::string>& modes, int trials = 1);

/// The document of a JSON file (parse errors fail the test by exception).
nlohmann::json ReadJsonFile(const std::filesystem::path& path);

/// A results.json without its trials' wall-clock field (the only field two
/// runs of one config may differ in), as text.
std::string ResultsWithoutWallClock(const std::filesystem::path& results_json);

}  // namespace atc::testing
