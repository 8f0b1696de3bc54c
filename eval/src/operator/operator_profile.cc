#include "atc/eval/operator/operator_profile.h"

#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"

namespace atc::eval {
namespace {

using Json = nlohmann::json;

// One numeric field: its JSON key, member, and admissible interval. The open
// ends matter (a zero speed would make the duration infinite).
struct NumericField {
  const char* key;
  double OperatorProfile::*member;
  double lo;
  bool lo_open;
  double hi;
  bool hi_open;
};

constexpr NumericField kNumericFields[] = {
    {"speed_mm_per_s", &OperatorProfile::speed_mm_per_s, 0.0, true, 200.0, false},
    {"stroke_spacing_mm", &OperatorProfile::stroke_spacing_mm, 0.0, true, 20.0, false},
    {"depth_of_cut_mm", &OperatorProfile::depth_of_cut_mm, 0.0, true, 20.0, false},
    {"stock_mm", &OperatorProfile::stock_mm, 0.0, false, 10.0, false},
    {"push_mm", &OperatorProfile::push_mm, 0.0, false, 5.0, false},
    {"shaft_normal_blend", &OperatorProfile::shaft_normal_blend, 0.0, false, 1.0, true},
    {"tremor_across_rms_mm", &OperatorProfile::tremor_across_rms_mm, 0.0, false, 5.0, false},
    {"tremor_along_rms_mm", &OperatorProfile::tremor_along_rms_mm, 0.0, false, 5.0, false},
    {"tremor_low_hz", &OperatorProfile::tremor_low_hz, 0.0, true, 100.0, false},
    {"tremor_high_hz", &OperatorProfile::tremor_high_hz, 0.0, true, 100.0, false},
    {"drift_across_rms_mm", &OperatorProfile::drift_across_rms_mm, 0.0, false, 10.0, false},
    {"drift_along_rms_mm", &OperatorProfile::drift_along_rms_mm, 0.0, false, 10.0, false},
    {"drift_cutoff_hz", &OperatorProfile::drift_cutoff_hz, 0.0, true, 5.0, false},
    {"return_speed_mm_per_s", &OperatorProfile::return_speed_mm_per_s, 0.0, true, 500.0, false},
};

// Empty when valid; otherwise the first broken rule, naming field and value.
std::string ValidationError(const OperatorProfile& p) {
  std::ostringstream out;
  if (p.name.empty()) return "field 'name' must not be empty";
  for (const NumericField& f : kNumericFields) {
    const double v = p.*(f.member);
    const bool ok = std::isfinite(v) && (f.lo_open ? v > f.lo : v >= f.lo) &&
                    (f.hi_open ? v < f.hi : v <= f.hi);
    if (!ok) {
      out << "field '" << f.key << "' = " << v << " must be in " << (f.lo_open ? '(' : '[') << f.lo
          << ", " << f.hi << (f.hi_open ? ')' : ']');
      return out.str();
    }
  }
  if (!(p.tremor_high_hz > p.tremor_low_hz)) {
    out << "field 'tremor_high_hz' = " << p.tremor_high_hz
        << " must be above 'tremor_low_hz' = " << p.tremor_low_hz;
    return out.str();
  }
  // The drift spectrum ends at 5x its cutoff; keep it clear of the tremor band
  // so that "drift" and "tremor" stay separable in the analysis.
  if (!(5.0 * p.drift_cutoff_hz <= p.tremor_low_hz)) {
    out << "field 'drift_cutoff_hz' = " << p.drift_cutoff_hz
        << " must be at most tremor_low_hz / 5 = " << p.tremor_low_hz / 5.0;
    return out.str();
  }
  return {};
}

OperatorProfile Experienced() {
  OperatorProfile p;
  p.name = "experienced";
  p.speed_mm_per_s = 15.0;
  p.stroke_spacing_mm = 4.25;
  p.tremor_across_rms_mm = 0.20;
  p.tremor_along_rms_mm = 0.04;
  p.drift_across_rms_mm = 0.40;
  p.drift_along_rms_mm = 0.08;
  p.push_mm = 0.35;
  return p;
}

OperatorProfile NoviceA() {
  OperatorProfile p;
  p.name = "novice_a";
  p.speed_mm_per_s = 12.0;
  p.stroke_spacing_mm = 4.75;
  p.tremor_across_rms_mm = 0.25;
  p.push_mm = 0.45;
  return p;
}

OperatorProfile NoviceB() {
  OperatorProfile p;
  p.name = "novice_b";
  p.speed_mm_per_s = 17.0;
  p.stroke_spacing_mm = 4.5;
  p.tremor_across_rms_mm = 0.30;
  p.tremor_along_rms_mm = 0.06;
  p.drift_across_rms_mm = 0.60;
  p.drift_along_rms_mm = 0.12;
  p.push_mm = 0.50;
  return p;
}

}  // namespace

void OperatorProfile::Validate() const {
  const std::string error = ValidationError(*this);
  ATC_THROW_UNLESS(error.empty(), "OperatorProfile '" << name << "': " << error);
}

std::vector<std::string> OperatorProfileNames() {
  return {"nominal", "experienced", "novice_a", "novice_b"};
}

OperatorProfile MakeOperatorProfile(std::string_view name) {
  if (name == "nominal") return OperatorProfile{};
  if (name == "experienced") return Experienced();
  if (name == "novice_a") return NoviceA();
  if (name == "novice_b") return NoviceB();
  std::ostringstream known;
  for (const std::string& n : OperatorProfileNames()) known << " " << n;
  ATC_THROW_UNLESS(false,
                   "unknown operator profile '" << name << "' (known:" << known.str() << ")");
  return {};
}

OperatorProfile ParseOperatorProfileJson(std::string_view text, std::string_view source) {
  const Json json = ParseExternalJson<Json>(text, std::string(source));
  ATC_THROW_UNLESS(json.is_object(), source << ": an operator profile must be a JSON object, not "
                                            << json.type_name());

  OperatorProfile profile;
  if (const auto it = json.find("base"); it != json.end()) {
    ATC_THROW_UNLESS(it->is_string(),
                     source << ": field 'base': must be a string (a profile name)");
    const std::string base = it->get<std::string>();
    bool known = false;
    for (const std::string& n : OperatorProfileNames()) known = known || n == base;
    ATC_THROW_UNLESS(known, source << ": field 'base': unknown operator profile '" << base << "'");
    profile = MakeOperatorProfile(base);
  }
  for (const auto& [key, value] : json.items()) {
    if (key == "base") continue;
    if (key == "name") {
      ATC_THROW_UNLESS(value.is_string(), source << ": field 'name': must be a string");
      profile.name = value.get<std::string>();
      continue;
    }
    if (key == "spiral_from_pole") {
      ATC_THROW_UNLESS(
          value.is_boolean(),
          source << ": field 'spiral_from_pole': must be true or false, not " << value.dump());
      profile.spiral_from_pole = value.get<bool>();
      continue;
    }
    const NumericField* field = nullptr;
    for (const NumericField& f : kNumericFields) {
      if (key == f.key) field = &f;
    }
    ATC_THROW_UNLESS(field != nullptr, source << ": field '" << key << "': unknown field");
    ATC_THROW_UNLESS(value.is_number(),
                     source << ": field '" << key << "': must be a number, not " << value.dump());
    profile.*(field->member) = value.get<double>();
  }
  const std::string error = ValidationError(profile);
  ATC_THROW_UNLESS(error.empty(), source << ": " << error);
  return profile;
}

OperatorProfile LoadOperatorProfile(const std::filesystem::path& path) {
  return ParseOperatorProfileJson(ReadFileToString(path), path.string());
}

std::string OperatorProfileToJson(const OperatorProfile& profile) {
  Json json = Json::object();
  json["name"] = profile.name;
  for (const NumericField& f : kNumericFields) json[f.key] = profile.*(f.member);
  json["spiral_from_pole"] = profile.spiral_from_pole;
  return json.dump(2) + "\n";
}

}  // namespace atc::eval
