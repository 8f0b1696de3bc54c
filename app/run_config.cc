#include "run_config.h"

#include <charconv>
#include <cmath>
#include <initializer_list>
#include <sstream>

#include <nlohmann/json.hpp>

#include "atc/common/burr.h"
#include "atc/common/error.h"
#include "atc/common/external_json.h"
#include "atc/common/file_io.h"
#include "atc/common/json_fields.h"
#include "atc/pipeline/pose_predictor_json.h"
#include "atc/pipeline/semi_automatic_json.h"

namespace atc::app {
namespace {

using nlohmann::json;

// Keys of the top level and of the nested objects, in the order
// FormatRunConfig writes them.
const std::initializer_list<std::string_view> kTopKeys = {
    "comment",      "constraints", "mode",       "radius_mm", "calibration", "motors",
    "stage_config", "tracker",     "hand",       "camera",    "igtl_bodies", "period_s",
    "telemetry",    "checks",      "prediction", "sam"};
const std::initializer_list<std::string_view> kCameraKeys = {"rate_hz", "latency_s", "noise_mm"};
const std::initializer_list<std::string_view> kBodyKeys = {"device", "bone"};
const std::initializer_list<std::string_view> kCheckKeys = {
    "tracker_timeout_s",        "future_stamp_tolerance_s", "max_pose_skew_s",
    "frozen_pose_timeout_s",    "max_pose_jump_mm",         "max_pose_jump_rad",
    "joint_feedback_timeout_s", "enable_timeout_s",         "following_error_limit_mm"};

// A string that is not empty (unless `allow_empty`) and has no NUL
// character, or `fallback` when absent.
std::string TextField(const JsonFields& f, const char* key, const std::string& fallback,
                      bool allow_empty = false) {
  if (!f.Has(key)) return fallback;
  const std::string s = f.String(key);
  if (!allow_empty && s.empty()) f.Expected(key, "a non-empty string", f.Value(key));
  if (s.find('\0') != std::string::npos) {
    f.Expected(key, "a string without NUL characters", f.Value(key));
  }
  return s;
}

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
// above so that a typo (seconds for milliseconds) cannot switch a check off
// (0 switches off the frozen-pose and pose-jump checks).
void ParseChecks(const JsonFields& f, RunConfig* c) {
  const JsonFields k = f.ObjectOrEmpty("checks");
  k.RejectUnknown(kCheckKeys);
  RunChecksConfig& x = c->checks;
  x.tracker_timeout_s =
      k.Number("tracker_timeout_s", x.tracker_timeout_s, FieldRange::AboveUpTo(0, 10));
  x.future_stamp_tolerance_s =
      k.Number("future_stamp_tolerance_s", x.future_stamp_tolerance_s, FieldRange::Closed(0, 1));
  x.max_pose_skew_s = k.Number("max_pose_skew_s", x.max_pose_skew_s, FieldRange::AboveUpTo(0, 1));
  const double frozen_default =
      c->tracker == TrackerBackend::kIgtl ? kIgtlFrozenPoseTimeoutS : x.frozen_pose_timeout_s;
  x.frozen_pose_timeout_s =
      k.Number("frozen_pose_timeout_s", frozen_default, FieldRange::Closed(0, 60));
  x.max_pose_jump_mm =
      k.Number("max_pose_jump_mm", x.max_pose_jump_mm, FieldRange::Closed(0, 1000));
  x.max_pose_jump_rad =
      k.Number("max_pose_jump_rad", x.max_pose_jump_rad, FieldRange::Closed(0, 3.14159));
  x.joint_feedback_timeout_s = k.Number("joint_feedback_timeout_s", x.joint_feedback_timeout_s,
                                        FieldRange::AboveUpTo(0, 10));
  if (!(x.joint_feedback_timeout_s > c->period_s)) {
    std::ostringstream what;
    what << "expected more than field 'period_s' = " << c->period_s
         << " s (the drives answer once per tick), got " << x.joint_feedback_timeout_s;
    k.Fail("joint_feedback_timeout_s", what.str());
  }
  x.enable_timeout_s =
      k.Number("enable_timeout_s", x.enable_timeout_s, FieldRange::AboveUpTo(0, 60));
  x.following_error_limit_mm = k.Number("following_error_limit_mm", x.following_error_limit_mm,
                                        FieldRange::AboveUpTo(0, 100));
}

void ParseConstraints(const JsonFields& f, RunConfig* c) {
  ATC_THROW_UNLESS(f.Has("constraints"),
                   f.file() << ": missing field 'constraints' (name at least one mesh file)");
  const json& list = f.Value("constraints");
  if (!list.is_array() || list.empty()) {
    f.Fail("constraints", std::string("expected a non-empty array of mesh files, got ") +
                              (list.is_array() ? "an empty array" : JsonFields::Shown(list)));
  }
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string key = "constraints[" + std::to_string(i) + "]";
    const json& v = list[i];
    if (!v.is_string()) f.Expected(key, "a string", v);
    const std::string& s = v.get_ref<const std::string&>();
    if (s.empty()) f.Expected(key, "a non-empty string", v);
    if (s.find('\0') != std::string::npos) f.Expected(key, "a string without NUL characters", v);
    c->constraints.push_back(s);
  }
}

void ParseMotors(const JsonFields& f, RunConfig* c) {
  const std::string motors = TextField(f, "motors", "sim");
  if (motors == "sim") {
    c->motors = MotorBackend::kSim;
  } else if (motors.rfind("socketcan:", 0) == 0) {
    c->motors = MotorBackend::kSocketCan;
    c->can_interface = motors.substr(10);
    if (!IsInterfaceName(c->can_interface)) {
      f.Expected("motors",
                 "socketcan:IFACE with an interface name of 1..15 characters, none of them '/', "
                 "':' or blank",
                 f.Value("motors"));
    }
  } else {
    f.Expected("motors", "sim or socketcan:IFACE", f.Value("motors"));
  }
}

void ParseTracker(const JsonFields& f, RunConfig* c) {
  const std::string tracker = TextField(f, "tracker", "sim");
  if (tracker == "sim") {
    c->tracker = TrackerBackend::kSim;
    return;
  }
  if (tracker.rfind("igtl:", 0) != 0)
    f.Expected("tracker", "sim or igtl:HOST:PORT", f.Value("tracker"));
  c->tracker = TrackerBackend::kIgtl;
  const std::string host_port = tracker.substr(5);
  const std::size_t colon = host_port.rfind(':');
  if (colon == std::string::npos) f.Expected("tracker", "igtl:HOST:PORT", f.Value("tracker"));
  std::string host = host_port.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);  // [IPv6]
  }
  if (!IsHostName(host)) {
    f.Expected("tracker", "igtl:HOST:PORT with a host name or address", f.Value("tracker"));
  }
  const std::string_view port = std::string_view(host_port).substr(colon + 1);
  int value = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (port.empty() || ec != std::errc() || end != port.data() + port.size() || value < 1 ||
      value > 65535) {
    f.Expected("tracker", "igtl:HOST:PORT with a port in 1..65535", f.Value("tracker"));
  }
  c->igtl_host = host;
  c->igtl_port = value;
}

}  // namespace

RunConfig ParseRunConfig(std::string_view text, const std::string& source) {
  const json root = ParseExternalJson<json>(text, source);
  const JsonFields f(root, source);
  f.RejectUnknown(kTopKeys);
  RunConfig c;
  c.source = source;
  c.comment = TextField(f, "comment", "", /*allow_empty=*/true);
  ParseConstraints(f, &c);
  if (f.Has("mode")) {
    try {
      c.mode = control::ParseMode(TextField(f, "mode", ""));
    } catch (const atc::Error&) {
      f.Expected("mode", "PCM, EM, SM or SAM", f.Value("mode"));
    }
  }
  // The ranges are those of the options the values end up in (PipelineOptions,
  // LoopOptions, SimulatedCameraOptions), so a parsed config never fails there.
  c.radius_mm = f.Number("radius_mm", c.radius_mm, BurrRadiusRange());
  c.radius_mm_given = f.Has("radius_mm");
  if (f.Has("calibration")) c.calibration = TextField(f, "calibration", "");
  ParseMotors(f, &c);
  if (f.Has("stage_config")) c.stage_config = TextField(f, "stage_config", "");
  ParseTracker(f, &c);
  c.hand = TextField(f, "hand", "");
  ATC_THROW_UNLESS(c.tracker != TrackerBackend::kSim || !c.hand.empty(),
                   source << ": missing field 'hand' (tracker 'sim' moves a scripted hand: a "
                             "t_s,x_mm,y_mm,z_mm file)");

  const JsonFields cam = f.ObjectOrEmpty("camera");
  cam.RejectUnknown(kCameraKeys);
  c.camera.rate_hz = cam.Number("rate_hz", c.camera.rate_hz, FieldRange::AboveUpTo(0, 10000));
  c.camera.latency_s = cam.Number("latency_s", c.camera.latency_s, {0, 10, true, false});
  c.camera.noise_mm = cam.Number("noise_mm", c.camera.noise_mm, FieldRange::Closed(0, 100));

  const JsonFields bodies = f.ObjectOrEmpty("igtl_bodies");
  bodies.RejectUnknown(kBodyKeys);
  c.igtl_device = TextField(bodies, "device", c.igtl_device);
  c.igtl_bone = TextField(bodies, "bone", c.igtl_bone);
  if (c.igtl_device == c.igtl_bone) {
    bodies.Expected("bone", "a name other than igtl_bodies.device", json(c.igtl_bone));
  }
  c.period_s = f.Number("period_s", c.period_s, FieldRange::Closed(1e-5, 1));
  c.telemetry = TextField(f, "telemetry", c.telemetry);
  ParseChecks(f, &c);
  c.prediction = pipeline::ReadPosePredictorOptions(f, "prediction");
  c.sam = pipeline::ReadSemiAutomaticOptions(f, "sam", c.radius_mm);
  ATC_THROW_UNLESS(c.mode != control::Mode::kSam || c.sam.enabled(),
                   source << ": field 'sam.region_min_K': required for mode SAM (with "
                             "'sam.region_max_K': the plan's volume, a box in the constraint "
                             "frame K)");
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
  j["prediction"] = pipeline::PosePredictorOptionsJson(c.prediction);
  if (c.sam.enabled()) j["sam"] = pipeline::SemiAutomaticOptionsJson(c.sam, true);
  return j.dump(2) + "\n";
}

}  // namespace atc::app
