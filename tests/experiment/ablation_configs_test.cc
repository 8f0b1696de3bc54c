// The ablation configs (datasets/experiments/ablations/): each parses, and
// differs from the paper config only in the fields its "ablation" list
// declares, both in the file (a copy of paper.json with those fields changed)
// and after parsing (the config that runs). A field changed without being
// declared, a declared field that no longer differs and a copy that drifted
// from paper.json all fail here. "operators.<field>" declares one field of the
// operator profiles, so a tremor ablation cannot also move a push unnoticed.
#include <algorithm>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/file_io.h"
#include "atc/experiment/experiment.h"

namespace atc::experiment {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

const fs::path kPaper = "datasets/experiments/paper.json";
const fs::path kAblations = "datasets/experiments/ablations";

// Fields that describe a config rather than run it.
const std::set<std::string> kDescriptive = {"name", "comment", "ablation"};

std::vector<fs::path> AblationFiles() {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(kAblations)) {
    if (e.path().extension() == ".json") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// The declared fields split into top-level keys and operator-profile fields.
struct Declared {
  std::set<std::string> top;
  std::set<std::string> profile;
};

Declared ReadDeclared(const json& raw, const std::string& file) {
  Declared d;
  EXPECT_TRUE(raw.contains("ablation") && raw.at("ablation").is_array()) << file;
  if (!raw.contains("ablation")) return d;
  const std::string prefix = "operators.";
  for (const json& entry : raw.at("ablation")) {
    const std::string key = entry.get<std::string>();
    EXPECT_EQ(kDescriptive.count(key), 0u) << file << ": '" << key << "' is descriptive";
    if (key.rfind(prefix, 0) == 0) {
      d.top.insert("operators");
      EXPECT_TRUE(d.profile.insert(key.substr(prefix.size())).second) << file << ": " << key;
    } else {
      EXPECT_TRUE(d.top.insert(key).second) << file << ": '" << key << "' twice";
    }
  }
  EXPECT_FALSE(d.top.empty()) << file << ": declares no field";
  return d;
}

// Top-level keys of two JSON objects whose values differ (absent = differs).
std::set<std::string> DifferingKeys(const json& a, const json& b) {
  std::set<std::string> keys;
  for (const auto& [k, v] : a.items()) {
    if (!b.contains(k) || b.at(k) != v) keys.insert(k);
  }
  for (const auto& [k, v] : b.items()) {
    if (!a.contains(k)) keys.insert(k);
  }
  return keys;
}

TEST(AblationConfigs, ThereAreTheShippedOnes) {
  std::set<std::string> stems;
  for (const fs::path& f : AblationFiles()) stems.insert(f.stem().string());
  for (const char* name : {"latency_0_tracking_1khz", "tremor_0", "tremor_isotropic",
                           "sm_amplitude_0", "sm_amplitude_0_75", "spindle_0", "spindle_150ms",
                           "tracker_noise_0_10", "tracker_noise_0_15", "finishing_pass"}) {
    EXPECT_EQ(stems.count(name), 1u) << name;
  }
}

// The file: paper.json's keys and values except the declared ones, which it
// must give; "name" is the file's stem so results and studies are named after it.
TEST(AblationConfigs, FilesAreThePaperConfigWithOnlyTheDeclaredFieldsChanged) {
  const json paper = json::parse(ReadFileToString(kPaper));
  for (const fs::path& file : AblationFiles()) {
    SCOPED_TRACE(file.string());
    const json raw = json::parse(ReadFileToString(file));
    const Declared declared = ReadDeclared(raw, file.string());
    EXPECT_EQ(raw.value("name", ""), file.stem().string());
    std::set<std::string> changed;
    for (const std::string& k : DifferingKeys(raw, paper)) {
      if (kDescriptive.count(k) == 0) changed.insert(k);
    }
    EXPECT_EQ(changed, declared.top) << "changed fields of the file against paper.json";
  }
}

// The parsed configs (whole operator profiles, every default filled in): they
// differ in the declared fields and nowhere else, so a declared field that
// repeats paper's value (e.g. the default 1.25 mm) is an error too.
TEST(AblationConfigs, ParsedConfigsDifferFromThePaperOnlyInTheDeclaredFields) {
  const json paper = json::parse(ExperimentConfigToJson(LoadExperimentConfig(kPaper)));
  for (const fs::path& file : AblationFiles()) {
    SCOPED_TRACE(file.string());
    const json raw = json::parse(ReadFileToString(file));
    const Declared declared = ReadDeclared(raw, file.string());
    const json parsed = json::parse(ExperimentConfigToJson(LoadExperimentConfig(file)));
    std::set<std::string> changed = DifferingKeys(parsed, paper);
    changed.erase("name");
    EXPECT_EQ(changed, declared.top);
    if (declared.top.count("operators") == 0) continue;
    // The same users, each changed in the declared profile fields only, and
    // every declared field changed for at least one user.
    EXPECT_FALSE(declared.profile.empty()) << "declare operators.<field>, not operators";
    const json& ours = parsed.at("operators");
    const json& theirs = paper.at("operators");
    ASSERT_EQ(ours.size(), theirs.size());
    std::set<std::string> changed_profile_fields;
    for (std::size_t i = 0; i < ours.size(); ++i) {
      const std::set<std::string> d = DifferingKeys(ours[i], theirs[i]);
      for (const std::string& k : d) {
        EXPECT_EQ(declared.profile.count(k), 1u) << "operators[" << i << "]." << k;
        changed_profile_fields.insert(k);
      }
    }
    EXPECT_EQ(changed_profile_fields, declared.profile);
  }
}

TEST(AblationConfigs, TheAblationListMustBeStrings) {
  EXPECT_THAT([] { ParseExperimentConfig(R"({"ablation": "camera_rate_hz"})", "a.json"); },
              ThrowsMessage<Error>(HasSubstr("a.json: field 'ablation'")));
  EXPECT_NO_THROW(ParseExperimentConfig(R"({"ablation": ["camera_rate_hz"]})", "a.json"));
}

}  // namespace
}  // namespace atc::experiment
