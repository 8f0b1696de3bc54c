// The run configuration of `atc run` (app/run_config.h): every field's
// default and parsed value, every error and its message, the shipped configs
// and the round trip through the canonical form.
#include "run_config.h"

#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"

#include "utils/error_of.h"
#include "utils/test_meshes.h"

namespace atc::app {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// The smallest valid config: a constraint, and the hand the simulated tracker needs.
const char* kMinimal = R"({"constraints": ["pocket.obj"], "hand": "home.csv")";

// `extra` (", key: value" pairs) added to the minimal config.
std::string With(const std::string& extra) { return std::string(kMinimal) + extra + "}"; }

std::string ErrorOf(const std::string& text) {
  return ::atc::testing::ErrorOf([&] { ParseRunConfig(text, "cfg.json"); });
}

TEST(RunConfig, EveryFieldHasItsDefault) {
  const RunConfig c = ParseRunConfig(With(""), "cfg.json");
  EXPECT_EQ(c.source, "cfg.json");
  EXPECT_EQ(c.comment, "");
  EXPECT_EQ(c.constraints, std::vector<std::string>{"pocket.obj"});
  EXPECT_EQ(c.mode, control::Mode::kEm);
  EXPECT_EQ(c.radius_mm, 2.5);
  EXPECT_FALSE(c.radius_mm_given);
  EXPECT_FALSE(c.calibration.has_value());
  EXPECT_EQ(c.motors, MotorBackend::kSim);
  EXPECT_EQ(c.can_interface, "");
  EXPECT_FALSE(c.stage_config.has_value());
  EXPECT_EQ(c.tracker, TrackerBackend::kSim);
  EXPECT_EQ(c.igtl_host, "");
  EXPECT_EQ(c.igtl_port, 0);
  EXPECT_EQ(c.hand, "home.csv");
  EXPECT_EQ(c.camera.rate_hz, 60.0);
  EXPECT_EQ(c.camera.latency_s, 0.01);
  EXPECT_EQ(c.camera.noise_mm, 0.0);
  EXPECT_EQ(c.igtl_device, "Tool");
  EXPECT_EQ(c.igtl_bone, "Reference");
  EXPECT_EQ(c.period_s, 1e-3);
  EXPECT_EQ(c.telemetry, "run.atctlm");
  EXPECT_EQ(c.checks.tracker_timeout_s, 0.1);
  EXPECT_EQ(c.checks.future_stamp_tolerance_s, 1e-3);
  EXPECT_EQ(c.checks.max_pose_skew_s, 5e-3);
  EXPECT_EQ(c.checks.frozen_pose_timeout_s, 0.0);  // Off with the noise-free simulated camera.
  EXPECT_EQ(c.checks.max_pose_jump_mm, 20.0);
  EXPECT_EQ(c.checks.max_pose_jump_rad, 0.5);
  EXPECT_EQ(c.checks.joint_feedback_timeout_s, 0.02);
  EXPECT_EQ(c.checks.enable_timeout_s, 0.5);
  EXPECT_EQ(c.checks.following_error_limit_mm, 3.0);
  // With a real tracker a pose re-sent unchanged becomes stale by default.
  EXPECT_EQ(ParseRunConfig(With(R"(, "tracker": "igtl:h:1")"), "c").checks.frozen_pose_timeout_s,
            kIgtlFrozenPoseTimeoutS);
  EXPECT_EQ(ParseRunConfig(
                With(R"(, "tracker": "igtl:h:1", "checks": {"frozen_pose_timeout_s": 0})"), "c")
                .checks.frozen_pose_timeout_s,
            0.0);
  // The struct's defaults are the file's defaults.
  RunConfig d;
  d.source = "cfg.json";
  d.constraints = {"pocket.obj"};
  d.hand = "home.csv";
  EXPECT_EQ(c, d);
  // Empty nested objects are their defaults too.
  EXPECT_EQ(ParseRunConfig(With(R"(, "camera": {}, "igtl_bodies": {}, "checks": {})"), "cfg.json"),
            c);
}

TEST(RunConfig, EveryFieldIsRead) {
  const RunConfig c = ParseRunConfig(R"({
      "comment": "all of them",
      "constraints": ["a.stl", "/abs/b.obj"],
      "mode": "SM",
      "radius_mm": 3.25,
      "calibration": "cal.json",
      "motors": "socketcan:vcan0",
      "stage_config": "stage.json",
      "tracker": "igtl:plus.local:18945",
      "hand": "h.csv",
      "camera": {"rate_hz": 300, "latency_s": 0.03, "noise_mm": 0.15},
      "igtl_bodies": {"device": "Stylus", "bone": "Bone"},
      "period_s": 0.002,
      "telemetry": "out/t.atctlm",
      "checks": {"tracker_timeout_s": 0.2, "future_stamp_tolerance_s": 0.002,
                 "max_pose_skew_s": 0.004, "frozen_pose_timeout_s": 0.7,
                 "max_pose_jump_mm": 11, "max_pose_jump_rad": 0.3,
                 "joint_feedback_timeout_s": 0.03, "enable_timeout_s": 0.9,
                 "following_error_limit_mm": 2.5}})",
                                     "cfg.json");
  EXPECT_EQ(c.comment, "all of them");
  EXPECT_EQ(c.constraints, (std::vector<std::string>{"a.stl", "/abs/b.obj"}));
  EXPECT_EQ(c.mode, control::Mode::kSm);
  EXPECT_EQ(c.radius_mm, 3.25);
  EXPECT_TRUE(c.radius_mm_given);
  EXPECT_EQ(c.calibration, "cal.json");
  EXPECT_EQ(c.motors, MotorBackend::kSocketCan);
  EXPECT_EQ(c.can_interface, "vcan0");
  EXPECT_EQ(c.stage_config, "stage.json");
  EXPECT_EQ(c.tracker, TrackerBackend::kIgtl);
  EXPECT_EQ(c.igtl_host, "plus.local");
  EXPECT_EQ(c.igtl_port, 18945);
  EXPECT_EQ(c.hand, "h.csv");
  EXPECT_EQ(c.camera, (RunCameraConfig{.rate_hz = 300, .latency_s = 0.03, .noise_mm = 0.15}));
  EXPECT_EQ(c.igtl_device, "Stylus");
  EXPECT_EQ(c.igtl_bone, "Bone");
  EXPECT_EQ(c.period_s, 0.002);
  EXPECT_EQ(c.telemetry, "out/t.atctlm");
  EXPECT_EQ(c.checks, (RunChecksConfig{.tracker_timeout_s = 0.2,
                                       .future_stamp_tolerance_s = 0.002,
                                       .max_pose_skew_s = 0.004,
                                       .frozen_pose_timeout_s = 0.7,
                                       .max_pose_jump_mm = 11,
                                       .max_pose_jump_rad = 0.3,
                                       .joint_feedback_timeout_s = 0.03,
                                       .enable_timeout_s = 0.9,
                                       .following_error_limit_mm = 2.5}));
}

// Every accepted "checks" value is one PipelineOptions accepts: the bounds
// of the config and the defaults map to options that validate, field by field.
TEST(RunConfig, ChecksMapToValidPipelineOptions) {
  const RunConfig lo = ParseRunConfig(With(R"(, "period_s": 1e-5, "checks": {
      "tracker_timeout_s": 1e-9, "future_stamp_tolerance_s": 0, "max_pose_skew_s": 1e-9,
      "frozen_pose_timeout_s": 0, "max_pose_jump_mm": 0, "max_pose_jump_rad": 0,
      "joint_feedback_timeout_s": 2e-5, "enable_timeout_s": 1e-9,
      "following_error_limit_mm": 1e-9})"),
                                      "c");
  const RunConfig hi = ParseRunConfig(With(R"(, "checks": {
      "tracker_timeout_s": 10, "future_stamp_tolerance_s": 1, "max_pose_skew_s": 1,
      "frozen_pose_timeout_s": 60, "max_pose_jump_mm": 1000, "max_pose_jump_rad": 3.14159,
      "joint_feedback_timeout_s": 10, "enable_timeout_s": 60,
      "following_error_limit_mm": 100})"),
                                      "c");
  for (const RunConfig& c : {lo, hi, ParseRunConfig(With(""), "c")}) {
    pipeline::PipelineOptions o;
    ApplyChecks(c.checks, &o);
    EXPECT_NO_THROW(o.Validate());
    EXPECT_EQ(o.tracker_timeout_s, c.checks.tracker_timeout_s);
    EXPECT_EQ(o.future_stamp_tolerance_s, c.checks.future_stamp_tolerance_s);
    EXPECT_EQ(o.max_pose_skew_s, c.checks.max_pose_skew_s);
    EXPECT_EQ(o.frozen_pose_timeout_s, c.checks.frozen_pose_timeout_s);
    EXPECT_EQ(o.max_pose_jump_mm, c.checks.max_pose_jump_mm);
    EXPECT_EQ(o.max_pose_jump_rad, c.checks.max_pose_jump_rad);
    EXPECT_EQ(o.joint_feedback_timeout_s, c.checks.joint_feedback_timeout_s);
    EXPECT_EQ(o.enable_timeout_s, c.checks.enable_timeout_s);
    EXPECT_EQ(o.following_error_limit_mm, c.checks.following_error_limit_mm);
  }
}

// The loop sends one SYNC per tick: a stage whose SYNC period differs from
// the loop period is refused, naming both fields and both files.
TEST(RunConfig, LoopPeriodMustEqualTheSyncPeriod) {
  const RunConfig c = ParseRunConfig(With(R"(, "period_s": 0.001)"), "run.json");
  EXPECT_NO_THROW(CheckLoopMatchesSync(c, 0.001, "stage.json"));
  EXPECT_NO_THROW(CheckLoopMatchesSync(c, 0.001 + 1e-12, "stage.json"));
  EXPECT_THAT(::atc::testing::ErrorOf([&] { CheckLoopMatchesSync(c, 0.002, "stage.json"); }),
              HasSubstr("run.json: field 'period_s' = 0.001 s differs from stage.json: "
                        "field 'sync_period_ms' = 2 ms (sync_period_s = 0.002 s)"));
  EXPECT_THROW(CheckLoopMatchesSync(c, 0.0005, "stage.json"), Error);
  EXPECT_THROW(CheckLoopMatchesSync(c, NAN, "stage.json"), Error);
}

TEST(RunConfig, ModesAndSpecsInTheirAcceptedForms) {
  EXPECT_EQ(ParseRunConfig(With(R"(, "mode": "pcm")"), "c").mode, control::Mode::kPcm);
  EXPECT_EQ(ParseRunConfig(With(R"(, "mode": " Em ")"), "c").mode, control::Mode::kEm);
  // The hand is only needed by the simulated tracker.
  const RunConfig igtl =
      ParseRunConfig(R"({"constraints": ["p.obj"], "tracker": "igtl:127.0.0.1:1"})", "c");
  EXPECT_EQ(igtl.hand, "");
  EXPECT_EQ(igtl.igtl_port, 1);
  // IPv6: the last colon separates the port; brackets are optional.
  for (const char* spec : {"igtl:::1:65535", "igtl:[::1]:65535"}) {
    const RunConfig c = ParseRunConfig(With(std::string(R"(, "tracker": ")") + spec + "\""), "c");
    EXPECT_EQ(c.igtl_host, "::1") << spec;
    EXPECT_EQ(c.igtl_port, 65535) << spec;
  }
  EXPECT_EQ(ParseRunConfig(With(R"(, "tracker": "igtl:h:018944")"), "c").igtl_port, 18944);
  EXPECT_EQ(ParseRunConfig(With(R"(, "motors": "socketcan:abcdefghijklmno")"), "c").can_interface,
            "abcdefghijklmno");  // 15 characters, the kernel's limit.
}

TEST(RunConfig, RangeBoundsAreAccepted) {
  const RunConfig lo = ParseRunConfig(With(R"(, "radius_mm": 1e-9, "period_s": 1e-5,
               "camera": {"rate_hz": 1e-9, "latency_s": 0, "noise_mm": 0})"),
                                      "c");
  EXPECT_EQ(lo.period_s, 1e-5);
  EXPECT_EQ(lo.camera.latency_s, 0.0);
  // A 1 s period needs a joint-feedback timeout above it (the default is 20 ms).
  // The radius's upper bound is the one of every burr radius (common/burr.h),
  // 10 mm; the run config accepted 50 before the ranges were made one.
  const RunConfig hi = ParseRunConfig(With(R"(, "radius_mm": 10, "period_s": 1,
               "camera": {"rate_hz": 10000, "latency_s": 9.999, "noise_mm": 100},
               "checks": {"joint_feedback_timeout_s": 1.001})"),
                                      "c");
  EXPECT_EQ(hi.radius_mm, 10.0);
  EXPECT_EQ(hi.camera.rate_hz, 10000.0);
  EXPECT_EQ(hi.camera.noise_mm, 100.0);
}

struct BadCase {
  const char* text;     // Whole config, or ", ..." added to the minimal one.
  const char* message;  // Expected substring after "cfg.json: ".
};

TEST(RunConfig, EachErrorNamesTheFileAndTheField) {
  const BadCase cases[] = {
      // The document.
      {"{", "invalid JSON"},
      {"[1]", "expected a JSON object"},
      {R"({"constraints": ["a"], "hand": "h", "radius_mm": 1e999})", "invalid JSON"},
      // Unknown keys, at every level, with the accepted ones listed.
      {R"(, "moters": "sim")",
       "unknown field 'moters' (expected one of: comment, constraints, mode, radius_mm, "
       "calibration, motors, stage_config, tracker, hand, camera, igtl_bodies, period_s, "
       "telemetry, checks, prediction, sam; did you mean 'motors'?)"},
      {R"(, "camera": {"rate": 60})",
       "unknown field 'camera.rate' (expected one of: rate_hz, latency_s, noise_mm; did you mean "
       "'rate_hz'?)"},
      {R"(, "igtl_bodies": {"tool": "T"})",
       "unknown field 'igtl_bodies.tool' (expected one of: device, bone)"},
      {R"(, "radius": 2)", "unknown field 'radius'"},
      // comment.
      {R"(, "comment": 1)", "field 'comment': expected a string, got 1"},
      // constraints.
      {R"({"hand": "h"})", "missing field 'constraints' (name at least one mesh file)"},
      {R"({"constraints": [], "hand": "h"})",
       "field 'constraints': expected a non-empty array of mesh files, got an empty array"},
      {R"({"constraints": "a.obj", "hand": "h"})",
       "field 'constraints': expected a non-empty array of mesh files, got 'a.obj'"},
      {R"({"constraints": ["a", 3], "hand": "h"})",
       "field 'constraints[1]': expected a string, got 3"},
      {R"({"constraints": [""], "hand": "h"})",
       "field 'constraints[0]': expected a non-empty string, got ''"},
      {R"({"constraints": ["a\u0000b"], "hand": "h"})",
       "field 'constraints[0]': expected a string without NUL characters, got a string of 3 "
       "bytes"},
      // mode.
      {R"(, "mode": "XM")", "field 'mode': expected PCM, EM, SM or SAM, got 'XM'"},
      {R"(, "mode": 1)", "field 'mode': expected PCM, EM, SM or SAM, got 1"},
      {R"(, "mode": "")", "field 'mode': expected PCM, EM, SM or SAM, got ''"},
      // radius_mm: the burr radius range of common/burr.h, (0, 10] (was (0, 50]).
      {R"(, "radius_mm": "2.5")", "field 'radius_mm': expected a number in (0, 10], got '2.5'"},
      {R"(, "radius_mm": true)", "field 'radius_mm': expected a number in (0, 10], got true"},
      {R"(, "radius_mm": 0)", "field 'radius_mm': expected a number in (0, 10], got 0"},
      {R"(, "radius_mm": -1)", "field 'radius_mm': expected a number in (0, 10], got -1"},
      {R"(, "radius_mm": 10.5)", "field 'radius_mm': expected a number in (0, 10], got 10.5"},
      // calibration, stage_config, hand, telemetry: non-empty strings.
      {R"(, "calibration": null)", "field 'calibration': expected a string, got null"},
      {R"(, "calibration": "")", "field 'calibration': expected a non-empty string, got ''"},
      {R"(, "stage_config": {})", "field 'stage_config': expected a string, got an object"},
      {R"({"constraints": ["a"]})",
       "missing field 'hand' (tracker 'sim' moves a scripted hand: a t_s,x_mm,y_mm,z_mm file)"},
      {R"({"constraints": ["a"], "hand": ""})",
       "field 'hand': expected a non-empty string, got ''"},
      {R"(, "telemetry": "")", "field 'telemetry': expected a non-empty string, got ''"},
      {R"(, "telemetry": ["t"])", "field 'telemetry': expected a string, got an array"},
      // motors.
      {R"(, "motors": "can0")", "field 'motors': expected sim or socketcan:IFACE, got 'can0'"},
      {R"(, "motors": "SIM")", "field 'motors': expected sim or socketcan:IFACE, got 'SIM'"},
      {R"(, "motors": "socketcan:")",
       "field 'motors': expected socketcan:IFACE with an interface name of 1..15 characters, "
       "none of them '/', ':' or blank, got 'socketcan:'"},
      {R"(, "motors": "socketcan:abcdefghijklmnop")",
       "field 'motors': expected socketcan:IFACE with an interface name of 1..15 characters, "
       "none of them '/', ':' or blank, got 'socketcan:abcdefghijklmnop'"},
      {R"(, "motors": "socketcan:can 0")",
       "field 'motors': expected socketcan:IFACE with an interface name of 1..15 characters"},
      {R"(, "motors": "socketcan:a/b")",
       "field 'motors': expected socketcan:IFACE with an interface name of 1..15 characters"},
      {R"(, "motors": "socketcan:..")",
       "field 'motors': expected socketcan:IFACE with an interface name of 1..15 characters"},
      // tracker.
      {R"(, "tracker": "ndi")", "field 'tracker': expected sim or igtl:HOST:PORT, got 'ndi'"},
      {R"(, "tracker": "igtl:18944")",
       "field 'tracker': expected igtl:HOST:PORT, got 'igtl:18944'"},
      {R"(, "tracker": "igtl::18944")",
       "field 'tracker': expected igtl:HOST:PORT with a host name or address, got 'igtl::18944'"},
      {R"(, "tracker": "igtl:a b:18944")",
       "field 'tracker': expected igtl:HOST:PORT with a host name or address, got "
       "'igtl:a b:18944'"},
      {R"(, "tracker": "igtl:[]:18944")",
       "field 'tracker': expected igtl:HOST:PORT with a host name or address, got "
       "'igtl:[]:18944'"},
      {R"(, "tracker": "igtl:h:0")",
       "field 'tracker': expected igtl:HOST:PORT with a port in 1..65535, got 'igtl:h:0'"},
      {R"(, "tracker": "igtl:h:65536")",
       "field 'tracker': expected igtl:HOST:PORT with a port in 1..65535, got 'igtl:h:65536'"},
      {R"(, "tracker": "igtl:h:189x")",
       "field 'tracker': expected igtl:HOST:PORT with a port in 1..65535, got 'igtl:h:189x'"},
      {R"(, "tracker": "igtl:h:+5")",
       "field 'tracker': expected igtl:HOST:PORT with a port in 1..65535, got 'igtl:h:+5'"},
      {R"(, "tracker": "igtl:h:-5")",
       "field 'tracker': expected igtl:HOST:PORT with a port in 1..65535, got 'igtl:h:-5'"},
      {R"(, "tracker": "igtl:h:")",
       "field 'tracker': expected igtl:HOST:PORT with a port in 1..65535, got 'igtl:h:'"},
      {R"(, "tracker": "igtl:h:99999999999999999999")",
       "field 'tracker': expected igtl:HOST:PORT with a port in 1..65535, got "
       "'igtl:h:99999999999999999999'"},
      // camera.
      {R"(, "camera": 5)", "field 'camera': expected an object, got 5"},
      {R"(, "camera": {"rate_hz": 0})",
       "field 'camera.rate_hz': expected a number in (0, 10000], got 0"},
      {R"(, "camera": {"rate_hz": 10001})",
       "field 'camera.rate_hz': expected a number in (0, 10000], got 10001"},
      {R"(, "camera": {"rate_hz": "60"})",
       "field 'camera.rate_hz': expected a number in (0, 10000], got '60'"},
      {R"(, "camera": {"latency_s": -0.001})",
       "field 'camera.latency_s': expected a number in [0, 10), got -0.001"},
      {R"(, "camera": {"latency_s": 10})",
       "field 'camera.latency_s': expected a number in [0, 10), got 10"},
      {R"(, "camera": {"noise_mm": -1})",
       "field 'camera.noise_mm': expected a number in [0, 100], got -1"},
      {R"(, "camera": {"noise_mm": 100.5})",
       "field 'camera.noise_mm': expected a number in [0, 100], got 100.5"},
      // igtl_bodies.
      {R"(, "igtl_bodies": ["Tool"])", "field 'igtl_bodies': expected an object, got an array"},
      {R"(, "igtl_bodies": {"device": ""})",
       "field 'igtl_bodies.device': expected a non-empty string, got ''"},
      {R"(, "igtl_bodies": {"bone": 7})", "field 'igtl_bodies.bone': expected a string, got 7"},
      {R"(, "igtl_bodies": {"device": "Reference"})",
       "field 'igtl_bodies.bone': expected a name other than igtl_bodies.device, got "
       "'Reference'"},
      // period_s.
      {R"(, "period_s": 0)", "field 'period_s': expected a number in [1e-05, 1], got 0"},
      {R"(, "period_s": 1e-6)", "field 'period_s': expected a number in [1e-05, 1], got 1e-06"},
      {R"(, "period_s": 1.5)", "field 'period_s': expected a number in [1e-05, 1], got 1.5"},
      // checks.
      {R"(, "checks": [])", "field 'checks': expected an object, got an array"},
      {R"(, "checks": {"tracker_timeout": 1})",
       "unknown field 'checks.tracker_timeout' (expected one of: tracker_timeout_s, "
       "future_stamp_tolerance_s, max_pose_skew_s, frozen_pose_timeout_s, max_pose_jump_mm, "
       "max_pose_jump_rad, joint_feedback_timeout_s, enable_timeout_s, "
       "following_error_limit_mm; did you mean 'tracker_timeout_s'?)"},
      {R"(, "checks": {"tracker_timeout_s": 0})",
       "field 'checks.tracker_timeout_s': expected a number in (0, 10], got 0"},
      {R"(, "checks": {"future_stamp_tolerance_s": -1e-3})",
       "field 'checks.future_stamp_tolerance_s': expected a number in [0, 1], got -0.001"},
      {R"(, "checks": {"max_pose_skew_s": 0})",
       "field 'checks.max_pose_skew_s': expected a number in (0, 1], got 0"},
      {R"(, "checks": {"frozen_pose_timeout_s": -1})",
       "field 'checks.frozen_pose_timeout_s': expected a number in [0, 60], got -1"},
      {R"(, "checks": {"max_pose_jump_mm": 1001})",
       "field 'checks.max_pose_jump_mm': expected a number in [0, 1000], got 1001"},
      {R"(, "checks": {"max_pose_jump_rad": 4})",
       "field 'checks.max_pose_jump_rad': expected a number in [0, 3.14159], got 4"},
      {R"(, "checks": {"joint_feedback_timeout_s": "1"})",
       "field 'checks.joint_feedback_timeout_s': expected a number in (0, 10], got '1'"},
      {R"(, "period_s": 0.05, "checks": {"joint_feedback_timeout_s": 0.05})",
       "field 'checks.joint_feedback_timeout_s': expected more than field 'period_s' = 0.05 s "
       "(the drives answer once per tick), got 0.05"},
      {R"(, "period_s": 0.03)",
       "field 'checks.joint_feedback_timeout_s': expected more than field 'period_s' = 0.03 s "
       "(the drives answer once per tick), got 0.02"},
      {R"(, "checks": {"enable_timeout_s": 0})",
       "field 'checks.enable_timeout_s': expected a number in (0, 60], got 0"},
      {R"(, "checks": {"following_error_limit_mm": 0})",
       "field 'checks.following_error_limit_mm': expected a number in (0, 100], got 0"},
  };
  for (const BadCase& b : cases) {
    const std::string text = b.text[0] == ',' ? With(b.text) : b.text;
    EXPECT_THAT(ErrorOf(text), HasSubstr(std::string("cfg.json: ") + b.message)) << text;
  }
}

TEST(RunConfig, UserTextInMessagesIsShortened) {
  // A long key is named by its length (JsonFields never prints more than 40
  // characters of user text).
  const std::string key(500, 'k');
  const std::string e = ErrorOf(With(", \"" + key + "\": 1"));
  EXPECT_THAT(e, HasSubstr("cfg.json: unknown field a string of 500 bytes (expected one of: "));
  EXPECT_LT(e.size(), 300u);
}

TEST(RunConfig, ReadRunConfigNamesAMissingFile) {
  EXPECT_THAT(::atc::testing::ErrorOf([] { ReadRunConfig("no/such/run.json"); }),
              HasSubstr("no/such/run.json"));
}

// The configs shipped in datasets/hw parse to what their comments describe,
// and each survives the round trip through the canonical form.
TEST(RunConfig, ShippedConfigsParseAndRoundTrip) {
  const RunConfig sim = ReadRunConfig("datasets/hw/sim.json");
  EXPECT_EQ(sim.constraints, std::vector<std::string>{"../replay/cuboid_pocket.obj"});
  EXPECT_EQ(sim.mode, control::Mode::kEm);
  EXPECT_EQ(sim.radius_mm, 2.5);
  EXPECT_EQ(sim.motors, MotorBackend::kSim);
  EXPECT_EQ(sim.tracker, TrackerBackend::kSim);
  EXPECT_EQ(sim.hand, "../replay/home.csv");
  EXPECT_EQ(sim.camera, (RunCameraConfig{.rate_hz = 60, .latency_s = 0.01, .noise_mm = 0}));
  EXPECT_EQ(sim.period_s, 0.001);
  EXPECT_EQ(sim.telemetry, "run.atctlm");
  EXPECT_FALSE(sim.calibration.has_value());

  const RunConfig tt = ReadRunConfig("datasets/hw/table-top.json");
  EXPECT_EQ(tt.constraints, std::vector<std::string>{"../geometries/cuboid_pocket/constraint.stl"});
  EXPECT_EQ(tt.motors, MotorBackend::kSocketCan);
  EXPECT_EQ(tt.can_interface, "can0");
  EXPECT_EQ(tt.tracker, TrackerBackend::kIgtl);
  EXPECT_EQ(tt.igtl_host, "127.0.0.1");
  EXPECT_EQ(tt.igtl_port, 18944);
  EXPECT_EQ(tt.igtl_device, "Tool");
  EXPECT_EQ(tt.igtl_bone, "Reference");
  EXPECT_EQ(tt.calibration, "calibration/cal.json");
  EXPECT_EQ(tt.telemetry, "table-top.atctlm");
  EXPECT_EQ(tt.hand, "");

  // Every config there, including ones added later.
  int n = 0;
  for (const auto& entry : fs::directory_iterator("datasets/hw")) {
    if (entry.path().extension() != ".json") continue;
    SCOPED_TRACE(entry.path().string());
    const RunConfig c = ReadRunConfig(entry.path());
    const std::string canonical = FormatRunConfig(c);
    RunConfig back = ParseRunConfig(canonical, c.source);
    EXPECT_EQ(back, c) << canonical;
    EXPECT_EQ(FormatRunConfig(back), canonical);
    ++n;
  }
  EXPECT_GE(n, 2);
}

// Random valid configs survive the canonical form unchanged.
TEST(RunConfig, RandomConfigsRoundTrip) {
  std::mt19937_64 rng = atc::testing::MakeRng(20240611);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const auto pick = [&](std::vector<std::string> v) {
    return v[static_cast<std::size_t>(u(rng) * static_cast<double>(v.size())) % v.size()];
  };
  for (int i = 0; i < 300; ++i) {
    RunConfig c;
    c.source = "random.json";
    c.comment = pick({"", "a comment", "\u00e9\u00e8 \"quoted\""});
    c.constraints.assign(1 + static_cast<std::size_t>(u(rng) * 3), pick({"a.obj", "/m/b.stl"}));
    c.mode = static_cast<control::Mode>(static_cast<int>(u(rng) * 3) % 3);
    if (u(rng) < 0.7) {
      c.radius_mm = 1e-3 + 9.99 * u(rng);
      c.radius_mm_given = true;
    }
    if (u(rng) < 0.5) c.calibration = pick({"cal.json", "../c/cal.json"});
    if (u(rng) < 0.5) {
      c.motors = MotorBackend::kSocketCan;
      c.can_interface = pick({"can0", "vcan12", "x"});
    }
    if (u(rng) < 0.5) c.stage_config = "stage.json";
    if (u(rng) < 0.5) {
      c.tracker = TrackerBackend::kIgtl;
      c.igtl_host = pick({"localhost", "10.0.0.2", "fe80::1%eth0"});
      c.igtl_port = 1 + static_cast<int>(u(rng) * 65534);
    }
    if (c.tracker == TrackerBackend::kSim || u(rng) < 0.5) c.hand = "h.csv";
    c.camera = {.rate_hz = 1 + 999 * u(rng), .latency_s = 0.1 * u(rng), .noise_mm = u(rng)};
    c.igtl_device = pick({"Tool", "StylusToTracker"});
    c.igtl_bone = "Reference";
    c.period_s = 1e-5 + 0.01 * u(rng);
    c.telemetry = pick({"run.atctlm", "/tmp/x.atctlm"});
    const std::string canonical = FormatRunConfig(c);
    EXPECT_EQ(ParseRunConfig(canonical, "random.json"), c) << canonical;
  }
}

// "prediction": the pipeline's latency compensation, off unless asked for.
TEST(RunConfig, PredictionIsReadCheckedAndRoundTrips) {
  EXPECT_FALSE(ParseRunConfig(With(""), "cfg.json").prediction.enabled);
  const RunConfig c =
      ParseRunConfig(With(R"(, "prediction": {"enabled": true, "theta": 0.6, "lead_s": 0.005,
             "max_horizon_s": 0.08, "max_frame_gap_s": 0.2})"),
                     "cfg.json");
  EXPECT_TRUE(c.prediction.enabled);
  EXPECT_EQ(c.prediction.theta, 0.6);
  EXPECT_EQ(c.prediction.lead_s, 0.005);
  EXPECT_EQ(c.prediction.max_horizon_s, 0.08);
  EXPECT_EQ(c.prediction.max_frame_gap_s, 0.2);
  EXPECT_EQ(ParseRunConfig(FormatRunConfig(c), c.source), c);
  pipeline::PipelineOptions po;
  po.prediction = c.prediction;
  EXPECT_NO_THROW(po.Validate());
  EXPECT_THAT(ErrorOf(With(R"(, "prediction": {"theta": 0})")),
              HasSubstr("cfg.json: field 'prediction.theta'"));
  EXPECT_THAT(ErrorOf(With(R"(, "prediction": {"max_horizon_s": 0.9})")),
              HasSubstr("cfg.json: field 'prediction.max_horizon_s'"));
  EXPECT_THAT(ErrorOf(With(R"(, "prediction": {"lead_s": 0.2})")),
              HasSubstr("cfg.json: field 'prediction.lead_s'"));
  EXPECT_THAT(ErrorOf(With(R"(, "prediction": {"horizon_s": 0.05})")),
              HasSubstr("prediction.horizon_s"));
}

TEST(RunConfig, SamIsReadCheckedAndRoundTrips) {
  EXPECT_FALSE(ParseRunConfig(With(""), "cfg.json").sam.enabled());
  const RunConfig c = ParseRunConfig(
      With(R"(, "mode": "sam", "sam": {"region_min_K": [-15, -15, -15], "region_max_K": [15, 15, 0],
             "step_mm": 0.5, "feed_mm_per_s": 30, "hold_margin_mm": 4, "max_passes": 2})"),
      "cfg.json");
  EXPECT_EQ(c.mode, control::Mode::kSam);
  EXPECT_EQ(c.sam.region_min_K, Eigen::Vector3d(-15, -15, -15));
  EXPECT_EQ(c.sam.region_max_K, Eigen::Vector3d(15, 15, 0));
  EXPECT_EQ(c.sam.step_mm, 0.5);
  EXPECT_EQ(c.sam.feed_mm_per_s, 30.0);
  EXPECT_EQ(c.sam.hold_margin_mm, 4.0);
  EXPECT_EQ(c.sam.max_passes, 2);
  EXPECT_EQ(c.sam.overshoot_mm, pipeline::SemiAutomaticOptions{}.overshoot_mm);
  EXPECT_EQ(ParseRunConfig(FormatRunConfig(c), c.source), c);
  pipeline::PipelineOptions po;
  po.mode = c.mode;
  po.sam = c.sam;
  EXPECT_NO_THROW(po.Validate());
  EXPECT_THAT(ErrorOf(With(R"(, "mode": "SAM")")),
              HasSubstr("cfg.json: field 'sam.region_min_K': required for mode SAM"));
  EXPECT_THAT(ErrorOf(With(R"(, "sam": {"region_min_K": [0, 0, 0]})")),
              HasSubstr("cfg.json: field 'sam.region_max_K': is required with the other corner"));
  EXPECT_THAT(ErrorOf(With(R"(, "sam": {"region_min_K": [0, 0, 0], "region_max_K": [1, 0, 1]})")),
              HasSubstr("cfg.json: field 'sam.region_max_K': must exceed region_min_K"));
  EXPECT_THAT(ErrorOf(With(R"(, "sam": {"region_min_K": [0, 0], "region_max_K": [1, 1, 1]})")),
              HasSubstr("cfg.json: field 'sam.region_min_K'"));
  EXPECT_THAT(
      ErrorOf(With(R"(, "sam": {"region_min_K": [0, 0, 0], "region_max_K": [9, 9, 9],
                     "step_mm": 3})")),
      HasSubstr("cfg.json: field 'sam': pipeline: sam: field 'step_mm' = 3 must be > 0 and below "
                "the burr radius 2.5 mm"));
  EXPECT_THAT(ErrorOf(With(R"(, "sam": {"feed_mm_per_s": 0})")),
              HasSubstr("cfg.json: field 'sam.feed_mm_per_s'"));
  EXPECT_THAT(ErrorOf(With(R"(, "sam": {"step": 1})")), HasSubstr("sam.step"));
}

// A step given alone takes the push with it (SemiAutomaticOptions::SetStep);
// a push given below the step is an error naming it.
TEST(RunConfig, SamPushReachesAStep) {
  const std::string region =
      R"(, "sam": {"region_min_K": [-9, -9, -9], "region_max_K": [9, 9, 0], )";
  EXPECT_EQ(ParseRunConfig(With(region + R"("step_mm": 2})"), "c").sam.overshoot_mm, 2.0);
  EXPECT_EQ(
      ParseRunConfig(With(region + R"("step_mm": 2, "overshoot_mm": 2.2})"), "c").sam.overshoot_mm,
      2.2);
  EXPECT_EQ(
      ParseRunConfig(With(region + R"("overshoot_mm": 2.2, "step_mm": 2})"), "c").sam.overshoot_mm,
      2.2);
  EXPECT_THAT(ErrorOf(With(region + R"("step_mm": 2, "overshoot_mm": 1.5})")),
              HasSubstr("field 'sam': pipeline: sam: field 'overshoot_mm' = 1.5 must be in "
                        "[step_mm = 2"));
}

}  // namespace
}  // namespace atc::app
