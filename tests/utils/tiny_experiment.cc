#include "utils/tiny_experiment.h"

#include <fstream>
#include <sstream>

namespace atc::testing {

std::string TinyExperimentConfig(const std::string& name,
                                 const std::vector<std::string>& geometries,
                                 const std::vector<std::string>& modes, int trials) {
  return nlohmann::json{
      {"name", name},      {"geometries", geometries}, {"modes", modes},       {"trials", trials},
      {"min_points", 200}, {"max_points", 200},        {"resolution_mm", 0.2}, {"rate_hz", 250}}
      .dump();
}

nlohmann::json ReadJsonFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return nlohmann::json::parse(text.str());
}

std::string ResultsWithoutWallClock(const std::filesystem::path& results_json) {
  nlohmann::json j = ReadJsonFile(results_json);
  for (auto& t : j.at("trials")) t.erase("wall_time_s");
  return j.dump(1);
}

}  // namespace atc::testing
