// The experiment's device choice ("device": stage | handheld_2r1p) and its
// latency compensation ("prediction"): config fields, the device's kinematics,
// reach and drives, and unreachable targets on the handheld.
#include "trial_device.h"

#include <cmath>
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "atc/common/error.h"
#include "atc/experiment/experiment.h"
#include "atc/geometry/primitives.h"
#include "atc/pipeline/atc_pipeline.h"
#include "atc/pipeline/fakes.h"

#include "trial_setup.h"

namespace atc::experiment {
namespace {

using Eigen::Vector3d;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(ExperimentConfigFutureWork, DefaultsAreTheStageWithoutPrediction) {
  const ExperimentConfig c = ParseExperimentConfig("{}", "c.json");
  EXPECT_EQ(c.device, "stage");
  EXPECT_FALSE(c.prediction.enabled);
  const internal::TrialSetup s = internal::MakeTrialSetup(c, control::Mode::kEm);
  EXPECT_FALSE(s.pipeline.prediction.enabled);
  EXPECT_EQ(internal::TrialSetupJson(s).at("device").at("name"), "stage");
}

TEST(ExperimentConfigFutureWork, FieldsParseRoundTripAndReachTheTrial) {
  const ExperimentConfig c = ParseExperimentConfig(
      R"({"device": "handheld_2r1p",
          "prediction": {"enabled": true, "theta": 0.7, "lead_s": 0.01, "max_horizon_s": 0.08}})",
      "c.json");
  EXPECT_EQ(c.device, "handheld_2r1p");
  EXPECT_TRUE(c.prediction.enabled);
  EXPECT_EQ(c.prediction.theta, 0.7);
  EXPECT_EQ(c.prediction.lead_s, 0.01);
  EXPECT_EQ(c.prediction.max_horizon_s, 0.08);
  const std::string json = ExperimentConfigToJson(c);
  EXPECT_EQ(ExperimentConfigToJson(ParseExperimentConfig(json, "results.json")), json);
  const internal::TrialSetup s = internal::MakeTrialSetup(c, control::Mode::kSm);
  EXPECT_EQ(s.pipeline.prediction, c.prediction);
  const nlohmann::json o = internal::TrialSetupJson(s);
  EXPECT_EQ(o.at("device").at("name"), "handheld_2r1p");
  EXPECT_EQ(o.at("pipeline").at("prediction").at("theta"), 0.7);
}

TEST(ExperimentConfigFutureWork, BadValuesNameTheField) {
  EXPECT_THAT([] { ParseExperimentConfig(R"({"device": "hexapod"})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr("c.json: field 'device'")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"prediction": {"thet": 0.5}})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr("prediction.thet")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"prediction": {"theta": 1.0}})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr("prediction.theta")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"prediction": {"max_horizon_s": 1}})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr("prediction.max_horizon_s")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"prediction": {"lead_s": 0.2}})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr("prediction.lead_s")));
  EXPECT_THAT([] { ParseExperimentConfig(R"({"prediction": {"enabled": 1}})", "c.json"); },
              ThrowsMessage<Error>(HasSubstr("prediction.enabled")));
}

TEST(ExperimentConfigFutureWork, ShippedConfigsDifferFromPaperOnlyInTheirField) {
  const ExperimentConfig paper = LoadExperimentConfig("datasets/experiments/paper.json");
  ExperimentConfig lc = LoadExperimentConfig("datasets/experiments/latency-compensation.json");
  ExperimentConfig hh = LoadExperimentConfig("datasets/experiments/handheld.json");
  EXPECT_TRUE(lc.prediction.enabled);
  EXPECT_EQ(lc.device, "stage");
  EXPECT_EQ(hh.device, "handheld_2r1p");
  EXPECT_FALSE(hh.prediction.enabled);
  lc.prediction = paper.prediction;
  lc.name = paper.name;
  hh.device = paper.device;
  hh.name = paper.name;
  EXPECT_EQ(ExperimentConfigToJson(lc), ExperimentConfigToJson(paper));
  EXPECT_EQ(ExperimentConfigToJson(hh), ExperimentConfigToJson(paper));
}

internal::TrialSetup DeviceSetup(const char* device) {
  ExperimentConfig c;
  c.device = device;
  return internal::MakeTrialSetup(c, control::Mode::kEm);
}

// Both devices put the home burr at the origin of D with the shaft along z
// and reach 12.5 mm from home; the handheld's reach is its spherical box.
TEST(TrialDevice, KinematicsAndReach) {
  const internal::TrialDevice stage = internal::MakeTrialDevice(DeviceSetup("stage"));
  const internal::TrialDevice hand = internal::MakeTrialDevice(DeviceSetup("handheld_2r1p"));
  EXPECT_EQ(stage.model->name(), "xyz_stage");
  EXPECT_EQ(hand.model->name(), "handheld_2r1p");
  for (const auto* d : {&stage, &hand}) {
    EXPECT_LT(d->model->HomePosition().norm(), 1e-12);
    EXPECT_LT((d->model->ShaftAxis(d->model->home_joints()) - Vector3d::UnitZ()).norm(), 1e-12);
    EXPECT_NEAR(d->model->ReachabilityMargin(Vector3d::Zero()), 12.5, 0.02);
  }
  // 11.5 mm sideways both ways with the burr retracted 10 mm towards the
  // pivot: inside the stage's cube, outside the handheld's cone band (53 mm
  // from the pivot: asin(11.5 / 53.3) = 0.218 > 0.21 rad).
  const Vector3d corner(11.5, 11.5, -10);
  EXPECT_TRUE(stage.model->Inverse(corner).ok());
  EXPECT_EQ(hand.model->Inverse(corner).status, kinematics::IkStatus::kUnreachable);
  // Extended, the handheld reaches further sideways than the cube.
  const Vector3d wide(0, 13.5, 10);
  EXPECT_FALSE(stage.model->Inverse(wide).ok());
  EXPECT_TRUE(hand.model->Inverse(wide).ok());
}

// The handheld's drives take joints in their own units (rad, rad, mm) and
// settle on the command; the burr goes where the kinematics say.
TEST(TrialDevice, HandheldDrivesFollowJointCommands) {
  const internal::TrialDevice hand = internal::MakeTrialDevice(DeviceSetup("handheld_2r1p"));
  const Vector3d q(0.1, -0.05, 3.0);
  pipeline::JointState js;
  for (int i = 0; i <= 300; ++i) {
    const double t = i * 1e-3;
    ASSERT_EQ(hand.bus->Read(t, &js), pipeline::HwStatus::kOk);
    ASSERT_EQ(hand.bus->Write(t, q, 0.0), pipeline::HwStatus::kOk);
  }
  EXPECT_LT((js.position - q).norm(), 1e-6);
  EXPECT_LT((hand.model->Forward(js.position) - hand.model->Forward(q)).norm(), 1e-4);
}

// A target beyond the handheld's reach: the pipeline's path, as on the real
// device: the speed law takes the power down towards the boundary, and past
// it the safe state holds the joints with the power off.
TEST(TrialDevice, UnreachableTargetOnTheHandheldPowersOff) {
  const internal::TrialSetup setup = DeviceSetup("handheld_2r1p");
  const internal::TrialDevice hand = internal::MakeTrialDevice(setup);
  const geometry::CollisionWorld world(
      geometry::MakeQuadPatch({-40, -40, 0}, {80, 0, 0}, {0, 80, 0}, 8, 8));
  // The hand comes down onto the floor and presses through it: the EM target
  // stays on the floor, ever further from home along the shaft.
  pipeline::FakeTracker tracker([](pipeline::TrackedBody b, double t) {
    if (b == pipeline::TrackedBody::kBone) return geometry::RigidTransform();
    return geometry::RigidTransform::Translation(Vector3d(0, 0, 5.0 - 20.0 * t));
  });
  pipeline::PipelineOptions po = setup.pipeline;
  pipeline::AtcPipeline atc(&world, hand.model.get(), hand.bus.get(), &tracker,
                            pipeline::PipelineCalibration{}, po);
  bool saw_reduced = false, saw_unreachable = false;
  for (int i = 0; i <= 1500; ++i) {
    const double t = i * 1e-3;
    const pipeline::TickResult& r = atc.Tick(t);
    const double home_z = 5.0 - 20.0 * t;
    // The target on the floor is this far from home along the shaft (+z of C).
    const double extension = 2.5 - home_z;
    if (r.safe_cause == pipeline::SafeCause::kUnreachable) {
      saw_unreachable = true;
      EXPECT_FALSE(r.powered);
      EXPECT_GT(extension, 12.5 - 0.1) << t;
    }
    if (r.powered && r.spindle_rpm < po.speed.max_rpm) saw_reduced = true;
    // Beyond the reach the power stays off. Once held, the burr on the floor
    // is re-seeded each tick, which the controller reports first (penetrating)
    // before the unreachable target: either cause is the safe state.
    if (extension > 12.6) {
      EXPECT_NE(r.safe_cause, pipeline::SafeCause::kNone) << t;
      EXPECT_FALSE(r.powered) << t;
    }
  }
  EXPECT_TRUE(saw_reduced);
  EXPECT_TRUE(saw_unreachable);
}

}  // namespace
}  // namespace atc::experiment
