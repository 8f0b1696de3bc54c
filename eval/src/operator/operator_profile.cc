#include "atc/eval/operator/operator_profile.h"

#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/json_fields.h"

namespace atc::eval {
namespace {

using Json = nlohmann::json;

// One numeric field: its JSON key, member, and admissible interval. The open
// ends matter (a zero speed would make the duration infinite).
struct NumericField {
  const char* key;
  double OperatorProfile::*member;
  FieldRange range;
};

const NumericField kNumericFields[] = {
    {"speed_mm_per_s", &OperatorProfile::speed_mm_per_s, FieldRange::AboveUpTo(0.0, 200.0)},
    {"stroke_spacing_mm", &OperatorProfile::stroke_spacing_mm, FieldRange::AboveUpTo(0.0, 20.0)},
    {"depth_of_cut_mm", &OperatorProfile::depth_of_cut_mm, FieldRange::AboveUpTo(0.0, 20.0)},
    {"stock_mm", &OperatorProfile::stock_mm, FieldRange::Closed(0.0, 10.0)},
    {"push_mm", &OperatorProfile::push_mm, FieldRange::Closed(0.0, 5.0)},
    {"shaft_normal_blend", &OperatorProfile::shaft_normal_blend, {0.0, 1.0, true, false}},
    {"tremor_across_rms_mm", &OperatorProfile::tremor_across_rms_mm, FieldRange::Closed(0.0, 5.0)},
    {"tremor_along_rms_mm", &OperatorProfile::tremor_along_rms_mm, FieldRange::Closed(0.0, 5.0)},
    {"tremor_low_hz", &OperatorProfile::tremor_low_hz, FieldRange::AboveUpTo(0.0, 100.0)},
    {"tremor_high_hz", &OperatorProfile::tremor_high_hz, FieldRange::AboveUpTo(0.0, 100.0)},
    {"drift_across_rms_mm", &OperatorProfile::drift_across_rms_mm, FieldRange::Closed(0.0, 10.0)},
    {"drift_along_rms_mm", &OperatorProfile::drift_along_rms_mm, FieldRange::Closed(0.0, 10.0)},
    {"drift_cutoff_hz", &OperatorProfile::drift_cutoff_hz, FieldRange::AboveUpTo(0.0, 5.0)},
    {"return_speed_mm_per_s", &OperatorProfile::return_speed_mm_per_s,
     FieldRange::AboveUpTo(0.0, 500.0)},
};

// Empty when valid; otherwise the first broken rule, naming field and value
// in the wording of the JSON field reader (json_fields.h).
std::string ValidationError(const OperatorProfile& p) {
  std::ostringstream out;
  if (p.name.empty()) return "field 'name': expected a non-empty string";
  for (const NumericField& f : kNumericFields) {
    const double v = p.*(f.member);
    if (!f.range.Contains(v)) {
      out << "field '" << f.key << "': expected a number " << f.range.Text() << ", got "
          << JsonFields::Shown(v);
      return out.str();
    }
  }
  if (!(p.tremor_high_hz > p.tremor_low_hz)) {
    out << "field 'tremor_high_hz': expected a number above 'tremor_low_hz' = " << p.tremor_low_hz
        << ", got " << p.tremor_high_hz;
    return out.str();
  }
  // The drift spectrum ends at 5x its cutoff; keep it clear of the tremor band
  // so that "drift" and "tremor" stay separable in the analysis.
  if (!(5.0 * p.drift_cutoff_hz <= p.tremor_low_hz)) {
    out << "field 'drift_cutoff_hz': expected at most tremor_low_hz / 5 = " << p.tremor_low_hz / 5.0
        << ", got " << p.drift_cutoff_hz;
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

std::vector<OperatorProfileNumericField> OperatorProfileNumericFields() {
  std::vector<OperatorProfileNumericField> out;
  for (const NumericField& f : kNumericFields) {
    out.push_back({f.key, f.member, f.range.lo, f.range.hi, f.range.lo_closed, f.range.hi_closed});
  }
  return out;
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
  const JsonFields f(json, std::string(source));
  std::vector<std::string> known = {"base", "name", "spiral_from_pole"};
  for (const NumericField& n : kNumericFields) known.emplace_back(n.key);
  f.RejectUnknown(known);

  OperatorProfile profile;
  if (f.Has("base")) {
    const std::string base = f.String("base");
    bool is_known = false;
    for (const std::string& n : OperatorProfileNames()) is_known = is_known || n == base;
    std::string names;
    for (const std::string& n : OperatorProfileNames()) names += (names.empty() ? "" : ", ") + n;
    if (!is_known) f.Expected("base", "a profile name (one of: " + names + ")", f.Value("base"));
    profile = MakeOperatorProfile(base);
  }
  profile.name = f.String("name", profile.name);
  profile.spiral_from_pole = f.Bool("spiral_from_pole", profile.spiral_from_pole);
  for (const NumericField& n : kNumericFields) {
    profile.*(n.member) = f.Number(n.key, profile.*(n.member), n.range);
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
