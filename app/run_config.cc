#include "run_config.h"

#include <charconv>
#include <cmath>
#include <initializer_list>
#include <sstream>

#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"

namespace atc::app {
namespace {

using nlohmann::json;

// Keys of the top level and of the nested objects, in the order
// FormatRunConfig writes them.
const std::initializer_list<const char*> kTopKeys = {
    "comment", "constraints", "mode",   "radius_mm",   "calibration", "motors",    "stage_config",
    "tracker", "hand",        "camera", "igtl_bodies", "period_s",    "telemetry", "checks"};
const std::initializer_list<const char*> kCameraKeys = {"rate_hz", "latency_s", "noise_mm"};
const std::initializer_list<const char*> kBodyKeys = {"device", "bone"};
const std::initializer_list<const char*> kCheckKeys = {
    "tracker_timeout_s",        "future_stamp_tolerance_s", "max_pose_skew_s",
    "frozen_pose_timeout_s",    "max_pose_jump_mm",         "max_pose_jump_rad",
    "joint_feedback_timeout_s", "enable_timeout_s",         "following_error_limit_mm"};

// Reads one JSON object's fields, naming "<source>: field '<prefix><key>'" in errors.
class Fields {
 public:
  Fields(const json& object, std::string source, std::string prefix)
      : object_(object), source_(std::move(source)), prefix_(std::move(prefix)) {}

  // Throws for a key that is not in `known` (a typo must not be ignored).
  void CheckKnown(std::initializer_list<const char*> known) const {
    for (const auto& [key, value] : object_.items()) {
      (void)value;
      bool found = false;
      for (const char* k : known) found = found || key == k;
      if (found) continue;
      std::ostringstream list;
      for (const char* k : known) list << (list.tellp() > 0 ? ", " : "") << k;
      ATC_THROW_UNLESS(false, source_ << ": unknown field '" << prefix_ << Shorten(key)
                                      << "' (expected one of " << list.str() << ")");
    }
  }

  bool Has(const char* key) const { return object_.contains(key); }

  // "<source>: field '<prefix><key>'".
  std::string Where(const char* key) const { return source_ + ": field '" + prefix_ + key + "'"; }

  // A finite number in [lo, hi] (open at the ends flagged), or `def` when absent.
  double Number(const char* key, double def, double lo, bool lo_open, double hi, bool hi_open,
                const char* rule) const {
    if (!Has(key)) return def;
    const json& j = object_.at(key);
    ATC_THROW_UNLESS(j.is_number(), Where(key) << " must be a number, got " << Kind(j));
    const double v = j.get<double>();
    const bool ok =
        std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
    ATC_THROW_UNLESS(ok, Where(key) << " = " << v << ": must be " << rule);
    return v;
  }

  // A string without NUL characters; non-empty unless `allow_empty`.
  std::string String(const char* key, const std::string& def, bool allow_empty = false) const {
    if (!Has(key)) return def;
    return StringValue(object_.at(key), Where(key), allow_empty);
  }

  // A nested object (an empty one when absent).
  Fields Object(const char* key) const {
    static const json kEmpty = json::object();
    if (!Has(key)) return Fields(kEmpty, source_, prefix_ + key + ".");
    const json& j = object_.at(key);
    ATC_THROW_UNLESS(j.is_object(), Where(key) << " must be an object, got " << Kind(j));
    return Fields(j, source_, prefix_ + key + ".");
  }

  const json& at(const char* key) const { return object_.at(key); }

  static std::string StringValue(const json& j, const std::string& where, bool allow_empty) {
    ATC_THROW_UNLESS(j.is_string(), where << " must be a string, got " << Kind(j));
    std::string s = j.get<std::string>();
    ATC_THROW_UNLESS(allow_empty || !s.empty(), where << " must not be empty");
    ATC_THROW_UNLESS(s.find('\0') == std::string::npos, where << " contains a NUL character");
    return s;
  }

  // The type of a JSON value, for "must be a number, got a string".
  static const char* Kind(const json& j) {
    switch (j.type()) {
      case json::value_t::null:
        return "null";
      case json::value_t::object:
        return "an object";
      case json::value_t::array:
        return "an array";
      case json::value_t::string:
        return "a string";
      case json::value_t::boolean:
        return "a boolean";
      case json::value_t::binary:
        return "binary data";
      case json::value_t::discarded:
        return "nothing";
      default:
        return "a number";
    }
  }

  // At most 40 characters of user text in a message.
  static std::string Shorten(std::string_view s) {
    return s.size() <= 40 ? std::string(s) : std::string(s.substr(0, 40)) + "...";
  }

 private:
  const json& object_;
  std::string source_;
  std::string prefix_;
};

// Linux network interface names (dev_valid_name): 1..15 bytes, not "." or
// "..", no '/', ':' or whitespace.
bool IsInterfaceName(std::string_view s) {
  if (s.empty() || s.size() > 15 || s == "." || s == "..") return false;
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '/' || c == ':' || u <= ' ' || u == 0x7f) return false;
  }
  return true;
}

// A host name, an IPv4 address or an IPv6 address (with an optional %zone).
bool IsHostName(std::string_view s) {
  if (s.empty() || s.size() > 253) return false;
  for (const char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '-' || c == '_' || c == ':' || c == '%';
    if (!ok) return false;
  }
  return true;
}

// "checks": the ranges are those PipelineOptions::Validate accepts, bounded
// above so that a typo (seconds for milliseconds) cannot switch a check off.
void ParseChecks(const Fields& f, RunConfig* c) {
  const Fields k = f.Object("checks");
  k.CheckKnown(kCheckKeys);
  RunChecksConfig& x = c->checks;
  x.tracker_timeout_s =
      k.Number("tracker_timeout_s", x.tracker_timeout_s, 0, true, 10, false, "in (0, 10] s");
  x.future_stamp_tolerance_s = k.Number("future_stamp_tolerance_s", x.future_stamp_tolerance_s, 0,
                                        false, 1, false, "in [0, 1] s");
  x.max_pose_skew_s =
      k.Number("max_pose_skew_s", x.max_pose_skew_s, 0, true, 1, false, "in (0, 1] s");
  const double frozen_default =
      c->tracker == TrackerBackend::kIgtl ? kIgtlFrozenPoseTimeoutS : x.frozen_pose_timeout_s;
  x.frozen_pose_timeout_s = k.Number("frozen_pose_timeout_s", frozen_default, 0, false, 60, false,
                                     "in [0, 60] s (0 = off)");
  x.max_pose_jump_mm = k.Number("max_pose_jump_mm", x.max_pose_jump_mm, 0, false, 1000, false,
                                "in [0, 1000] mm (0 = off)");
  x.max_pose_jump_rad = k.Number("max_pose_jump_rad", x.max_pose_jump_rad, 0, false, 3.14159, false,
                                 "in [0, 3.14159] rad (0 = off)");
  x.joint_feedback_timeout_s = k.Number("joint_feedback_timeout_s", x.joint_feedback_timeout_s, 0,
                                        true, 10, false, "in (0, 10] s");
  ATC_THROW_UNLESS(x.joint_feedback_timeout_s > c->period_s,
                   k.Where("joint_feedback_timeout_s")
                       << " = " << x.joint_feedback_timeout_s
                       << " s: must exceed field 'period_s' = " << c->period_s
                       << " s (the drives answer once per tick)");
  x.enable_timeout_s =
      k.Number("enable_timeout_s", x.enable_timeout_s, 0, true, 60, false, "in (0, 60] s");
  x.following_error_limit_mm = k.Number("following_error_limit_mm", x.following_error_limit_mm, 0,
                                        true, 100, false, "in (0, 100] mm");
}

}  // namespace

RunConfig ParseRunConfig(std::string_view text, const std::string& source) {
  const json root = ParseExternalJson<json>(text, source);
  ATC_THROW_UNLESS(root.is_object(), source << ": expected a JSON object");
  const Fields f(root, source, "");
  f.CheckKnown(kTopKeys);
  RunConfig c;
  c.source = source;
  c.comment = f.String("comment", "", /*allow_empty=*/true);

  ATC_THROW_UNLESS(f.Has("constraints"), f.Where("constraints")
                                             << " is missing: name at least one mesh file");
  const json& constraints = f.at("constraints");
  ATC_THROW_UNLESS(constraints.is_array() && !constraints.empty(),
                   f.Where("constraints")
                       << " must be a non-empty array of mesh files, got "
                       << (constraints.is_array() ? "an empty array" : Fields::Kind(constraints)));
  for (std::size_t i = 0; i < constraints.size(); ++i) {
    c.constraints.push_back(Fields::StringValue(
        constraints[i], f.Where("constraints") + "[" + std::to_string(i) + "]", false));
  }

  if (f.Has("mode")) {
    const std::string mode = f.String("mode", "");
    try {
      c.mode = control::ParseMode(mode);
    } catch (const atc::Error&) {
      ATC_THROW_UNLESS(
          false, f.Where("mode") << " = '" << Fields::Shorten(mode) << "': expected PCM, EM or SM");
    }
  }
  // The ranges are those of the options the values end up in (PipelineOptions,
  // LoopOptions, SimulatedCameraOptions), so a parsed config never fails there.
  c.radius_mm = f.Number("radius_mm", c.radius_mm, 0, true, 50, false, "in (0, 50] mm");
  c.radius_mm_given = f.Has("radius_mm");
  if (f.Has("calibration")) c.calibration = f.String("calibration", "");

  const std::string motors = f.String("motors", "sim");
  if (motors == "sim") {
    c.motors = MotorBackend::kSim;
  } else if (motors.rfind("socketcan:", 0) == 0) {
    c.motors = MotorBackend::kSocketCan;
    c.can_interface = motors.substr(10);
    ATC_THROW_UNLESS(IsInterfaceName(c.can_interface),
                     f.Where("motors") << " = '" << Fields::Shorten(motors)
                                       << "': the interface name must have 1..15 characters, "
                                          "none of them '/', ':' or blank");
  } else {
    ATC_THROW_UNLESS(false, f.Where("motors") << " = '" << Fields::Shorten(motors)
                                              << "': expected sim or socketcan:IFACE");
  }
  if (f.Has("stage_config")) c.stage_config = f.String("stage_config", "");

  const std::string tracker = f.String("tracker", "sim");
  if (tracker == "sim") {
    c.tracker = TrackerBackend::kSim;
  } else if (tracker.rfind("igtl:", 0) == 0) {
    c.tracker = TrackerBackend::kIgtl;
    const std::string where = f.Where("tracker") + " = '" + Fields::Shorten(tracker) + "'";
    const std::string host_port = tracker.substr(5);
    const std::size_t colon = host_port.rfind(':');
    ATC_THROW_UNLESS(colon != std::string::npos, where << ": expected igtl:HOST:PORT");
    std::string host = host_port.substr(0, colon);
    if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
      host = host.substr(1, host.size() - 2);  // [IPv6]
    }
    ATC_THROW_UNLESS(IsHostName(host), where << ": bad host (expected a name or an address)");
    const std::string_view port = std::string_view(host_port).substr(colon + 1);
    int value = 0;
    const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
    ATC_THROW_UNLESS(!port.empty() && ec == std::errc() && end == port.data() + port.size() &&
                         value >= 1 && value <= 65535,
                     where << ": bad port (expected an integer in 1..65535)");
    c.igtl_host = host;
    c.igtl_port = value;
  } else {
    ATC_THROW_UNLESS(false, f.Where("tracker") << " = '" << Fields::Shorten(tracker)
                                               << "': expected sim or igtl:HOST:PORT");
  }
  c.hand = f.String("hand", "");
  ATC_THROW_UNLESS(c.tracker != TrackerBackend::kSim || !c.hand.empty(),
                   f.Where("hand") << " is missing: tracker 'sim' moves a scripted hand "
                                      "(a t_s,x_mm,y_mm,z_mm file)");

  const Fields cam = f.Object("camera");
  cam.CheckKnown(kCameraKeys);
  c.camera.rate_hz =
      cam.Number("rate_hz", c.camera.rate_hz, 0, true, 10000, false, "in (0, 10000] Hz");
  c.camera.latency_s =
      cam.Number("latency_s", c.camera.latency_s, 0, false, 10, true, "in [0, 10) s");
  c.camera.noise_mm =
      cam.Number("noise_mm", c.camera.noise_mm, 0, false, 100, false, "in [0, 100] mm");

  const Fields bodies = f.Object("igtl_bodies");
  bodies.CheckKnown(kBodyKeys);
  c.igtl_device = bodies.String("device", c.igtl_device);
  c.igtl_bone = bodies.String("bone", c.igtl_bone);
  ATC_THROW_UNLESS(c.igtl_device != c.igtl_bone, bodies.Where("bone")
                                                     << " = '" << Fields::Shorten(c.igtl_bone)
                                                     << "': the same name as igtl_bodies.device");

  c.period_s = f.Number("period_s", c.period_s, 1e-5, false, 1, false, "in [1e-5, 1] s");
  c.telemetry = f.String("telemetry", c.telemetry);
  ParseChecks(f, &c);
  return c;
}

void ApplyChecks(const RunChecksConfig& k, pipeline::PipelineOptions* o) {
  o->tracker_timeout_s = k.tracker_timeout_s;
  o->future_stamp_tolerance_s = k.future_stamp_tolerance_s;
  o->max_pose_skew_s = k.max_pose_skew_s;
  o->frozen_pose_timeout_s = k.frozen_pose_timeout_s;
  o->max_pose_jump_mm = k.max_pose_jump_mm;
  o->max_pose_jump_rad = k.max_pose_jump_rad;
  o->joint_feedback_timeout_s = k.joint_feedback_timeout_s;
  o->enable_timeout_s = k.enable_timeout_s;
  o->following_error_limit_mm = k.following_error_limit_mm;
}

void CheckLoopMatchesSync(const RunConfig& config, double sync_period_s,
                          const std::string& stage_source) {
  ATC_THROW_UNLESS(std::abs(config.period_s - sync_period_s) <= 1e-9,
                   config.source << ": field 'period_s' = " << config.period_s << " s differs from "
                                 << stage_source << ": field 'sync_period_ms' = "
                                 << 1e3 * sync_period_s << " ms (sync_period_s = " << sync_period_s
                                 << " s): the loop sends one SYNC per tick, so the loop period "
                                    "and the drives' interpolation period must be equal");
}

RunConfig ReadRunConfig(const std::filesystem::path& path) {
  return ParseRunConfig(ReadFileToString(path), path.string());
}

std::string FormatRunConfig(const RunConfig& c) {
  json j = json::object();
  if (!c.comment.empty()) j["comment"] = c.comment;
  j["constraints"] = c.constraints;
  j["mode"] = std::string(control::ToString(c.mode));
  // Only when given: with a calibration, a written radius must agree with it.
  if (c.radius_mm_given) j["radius_mm"] = c.radius_mm;
  if (c.calibration) j["calibration"] = *c.calibration;
  j["motors"] =
      c.motors == MotorBackend::kSim ? std::string("sim") : "socketcan:" + c.can_interface;
  if (c.stage_config) j["stage_config"] = *c.stage_config;
  j["tracker"] = c.tracker == TrackerBackend::kSim
                     ? std::string("sim")
                     : "igtl:" + c.igtl_host + ":" + std::to_string(c.igtl_port);
  if (!c.hand.empty()) j["hand"] = c.hand;
  j["camera"] = {{"rate_hz", c.camera.rate_hz},
                 {"latency_s", c.camera.latency_s},
                 {"noise_mm", c.camera.noise_mm}};
  j["igtl_bodies"] = {{"device", c.igtl_device}, {"bone", c.igtl_bone}};
  j["period_s"] = c.period_s;
  j["telemetry"] = c.telemetry;
  const RunChecksConfig& k = c.checks;
  j["checks"] = {{"tracker_timeout_s", k.tracker_timeout_s},
                 {"future_stamp_tolerance_s", k.future_stamp_tolerance_s},
                 {"max_pose_skew_s", k.max_pose_skew_s},
                 {"frozen_pose_timeout_s", k.frozen_pose_timeout_s},
                 {"max_pose_jump_mm", k.max_pose_jump_mm},
                 {"max_pose_jump_rad", k.max_pose_jump_rad},
                 {"joint_feedback_timeout_s", k.joint_feedback_timeout_s},
                 {"enable_timeout_s", k.enable_timeout_s},
                 {"following_error_limit_mm", k.following_error_limit_mm}};
  return j.dump(2) + "\n";
}

}  // namespace atc::app
