#pragma once
// The small experiments of the command-line tests (`atc experiment`, `atc
// study`, under mpirun or not): a config that runs in seconds, and the
// reading of what the runs wrote.

#include <filesystem>
#include <map>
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

/// A trial as a run left it: its wall time and its files' modification
/// times (ticks of std::filesystem::file_time_type); a rerun changes both.
struct WrittenTrial {
  double wall_time_s{0.0};
  std::vector<long long> written;
};

/// Every trial of DIR/results.json by "geometry mode trial" (a trial listed
/// twice or a missing file fails the test); empty without a results.json.
/// results.json is replaced atomically, so a running run's is never half.
std::map<std::string, WrittenTrial> WrittenTrials(const std::filesystem::path& dir);

/// Expects each trial of `kept` (what WrittenTrials read before a rerun) in
/// `now` (what it read after) once and not run again: the same wall time and
/// its files not rewritten. A kept trial missing from `now` is a fatal
/// failure (callers wrap the call in ASSERT_NO_FATAL_FAILURE).
void ExpectKeptTrialsNotRunAgain(const std::map<std::string, WrittenTrial>& now,
                                 const std::map<std::string, WrittenTrial>& kept);

}  // namespace atc::testing
