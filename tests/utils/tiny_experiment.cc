#include "utils/tiny_experiment.h"

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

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

std::map<std::string, WrittenTrial> WrittenTrials(const std::filesystem::path& dir) {
  std::map<std::string, WrittenTrial> trials;
  if (!std::filesystem::exists(dir / "results.json")) return trials;
  const nlohmann::json j = ReadJsonFile(dir / "results.json");
  for (const auto& t : j.at("trials")) {
    const std::string key = t.at("geometry").get<std::string>() + " " +
                            t.at("mode").get<std::string>() + " " +
                            std::to_string(t.at("trial").get<int>());
    WrittenTrial w{t.at("wall_time_s").get<double>(), {}};
    for (const auto& f : t.at("files")) {
      const std::filesystem::path file = dir / f.get<std::string>();
      std::error_code ec;
      const auto when = std::filesystem::last_write_time(file, ec);
      EXPECT_FALSE(ec) << file << ": " << ec.message();
      if (!ec) w.written.push_back(when.time_since_epoch().count());
    }
    EXPECT_TRUE(trials.emplace(key, w).second) << dir << ": " << key << " twice";
  }
  return trials;
}

void ExpectKeptTrialsNotRunAgain(const std::map<std::string, WrittenTrial>& now,
                                 const std::map<std::string, WrittenTrial>& kept) {
  for (const auto& [key, k] : kept) {
    ASSERT_EQ(now.count(key), 1u) << key;
    EXPECT_EQ(now.at(key).wall_time_s, k.wall_time_s) << key << " ran again";
    EXPECT_EQ(now.at(key).written, k.written) << key << "'s files were rewritten";
  }
}

}  // namespace atc::testing
