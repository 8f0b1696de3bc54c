#pragma once
// The device in the simulated operator's hand: its kinematic model and its
// drives (a MotorBus), chosen by the config's "device".
//
//  - "stage": the table-top prototype of the paper (Sec. 2.7), XyzStage and
//    SimulatedStage, as every result so far was made.
//  - "handheld_2r1p": the handheld device of Fig. 1 the paper's Sec. 4 looks
//    forward to (two rotations about a pivot, one translation along the
//    shaft; kinematics/handheld_2r1p.h). Its joint frame is placed so that the
//    home burr sits at the origin of D with the shaft along z, like the
//    stage's; the reach is its spherical box (about +-12.5 mm around home,
//    10 to 15 mm sideways depending on the extension) instead of the 25 mm
//    cube. Its drives are not known: the same first-order axis model as the
//    stage's, per joint in units scaled to the burr (rad times the shaft
//    length), so the burr near home moves as fast as on the stage and the
//    comparison isolates the kinematics and the reach. Unreachable targets
//    take the pipeline's path (speed law, then the safe state: power off).

#include <memory>

#include <nlohmann/json.hpp>

#include "atc/kinematics/handheld_2r1p.h"
#include "atc/kinematics/kinematic_model.h"
#include "atc/pipeline/hardware.h"

#include "trial_setup.h"

namespace atc::experiment::internal {

struct TrialDevice {
  std::unique_ptr<kinematics::KinematicModel> model;
  std::unique_ptr<pipeline::MotorBus> bus;  ///< Configured and activated.
};

/// The handheld's options in the trial: Handheld2R1P's defaults with the
/// pivot at -shaft_length_mm along z of C = D (home burr at the origin).
kinematics::Handheld2R1POptions TrialHandheldOptions();

/// The device `setup.device` names. @throws atc::Error for an unknown name.
TrialDevice MakeTrialDevice(const TrialSetup& setup);

/// {"name", and for the handheld its kinematics and the joint scale}.
nlohmann::json TrialDeviceJson(const TrialSetup& setup);

}  // namespace atc::experiment::internal
