#include "trial_setup.h"

#include <cmath>

#include "atc/pipeline/pose_predictor_json.h"
#include "atc/pipeline/semi_automatic_json.h"

#include "trial_device.h"

namespace atc::experiment::internal {
namespace {

using nlohmann::json;

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json SweepJson(const geometry::SweepOptions& s) {
  return {{"contact_tolerance_mm", s.contact_tolerance_mm},
          {"penetration_tolerance_mm", s.penetration_tolerance_mm},
          {"inward_tolerance_mm", s.inward_tolerance_mm},
          {"tie_tolerance_mm", s.tie_tolerance_mm},
          {"vector_casts", s.vector_casts}};
}

json PipelineJson(const pipeline::PipelineOptions& p) {
  const auto& sm = p.smoothing;
  const auto& pc = p.controller;
  return {
      {"radius_mm",
       pc.radius_mm},  // The key of the results contract; controller.radius_mm is its home.
      {"tracker_timeout_s", p.tracker_timeout_s},
      {"rigid_tolerance", p.rigid_tolerance},
      {"following_error_limit_mm", p.following_error_limit_mm},
      {"recover_hold_s", p.recover_hold_s},
      {"pcm_contact_tolerance_mm", p.pcm.contact_tolerance_mm},
      {"pcm_release_band_mm", p.pcm.release_band_mm},
      {"speed",
       {{"max_rpm", p.speed.max_rpm}, {"min_rpm", p.speed.min_rpm}, {"ramp_mm", p.speed.ramp_mm}}},
      {"smoothing",
       {{"pattern", std::string(control::ToString(sm.pattern))},
        {"amplitude_mm", sm.amplitude_mm},
        {"frequency_hz", sm.frequency_hz},
        {"lissajous_a", sm.lissajous_a},
        {"lissajous_b", sm.lissajous_b},
        {"lissajous_phase_rad", sm.lissajous_phase_rad},
        {"fade_in_s", sm.fade_in_s},
        {"max_speed_mm_per_s", sm.max_speed_mm_per_s},
        // A K direction under its first key: results.json is a contract (docs/frames.md).
        {"reference_direction_D", Vec(sm.reference_direction_K)}}},
      {"controller",
       {{"radius_mm", pc.radius_mm},
        {"max_sweeps", pc.max_sweeps},
        {"slide_after_contact", pc.slide_after_contact},
        {"min_move_mm", pc.min_move_mm},
        {"near_contact_mm", pc.near_contact_mm},
        {"cache_margin_mm", pc.cache_margin_mm},
        {"cache_capacity", pc.cache_capacity},
        {"sweep", SweepJson(pc.sweep)}}},
      {"prediction", pipeline::PosePredictorOptionsJson(p.prediction)},
      // The region is each SAM trial's stock (sam_trial.h), not an option.
      {"sam", pipeline::SemiAutomaticOptionsJson(p.sam, false)}};
}

json HardwareJson(const TrialSetup& s) {
  const auto& c = s.camera;
  const auto& d = s.stage.dynamics;
  return {{"camera",
           {{"rate_hz", c.rate_hz},
            {"first_frame_s", c.first_frame_s},
            {"latency_s", c.latency_s},
            {"stamp_error_s", c.stamp_error_s},
            {"position_noise_mm", c.position_noise_mm},
            {"rotation_noise_rad", c.rotation_noise_rad},
            {"dropout_probability", c.dropout_probability},
            {"dropout_burst_frames", c.dropout_burst_frames}}},
          {"stage",
           {{"time_constant_s", d.time_constant_s},
            {"max_velocity_mm_per_s", d.max_velocity},
            {"max_acceleration_mm_per_s2", d.max_acceleration},
            {"initial_position_mm", Vec(s.stage.initial_position_mm)},
            {"joint_min_mm", Vec(s.stage.joint_min_mm)},
            {"joint_max_mm", Vec(s.stage.joint_max_mm)}}},
          {"spindle",
           {{"nominal_rpm", s.spindle.nominal_rpm},
            {"cutting_threshold_rpm", s.spindle.cutting_threshold_rpm},
            {"spin_up_s", s.spindle.spin_up_s},
            {"spin_down_s", s.spindle.spin_down_s},
            {"dead_time_s", s.spindle.dead_time_s}}}};
}

json MeasurementJson(const TrialSetup& s) {
  const auto& b = s.block;
  const auto& g = s.digitizer;
  return {{"dexel_block",
           {{"size_mm", Vec(b.size)},
            {"origin_K_mm", Vec(b.X_KB.translation())},
            {"resolution_mm", b.resolution},
            {"max_intervals", b.max_intervals},
            {"keep_capsules", b.keep_capsules},
            {"index_cell_size_mm", b.index_cell_size},
            {"probe_subsample_stride", b.probe_subsample_stride}}},
          {"merged_cut", {{"tolerance_mm", s.cut.tolerance_mm}, {"max_steps", s.cut.max_steps}}},
          {"digitizer",
           {{"min_points", g.min_points},
            {"max_points", g.max_points},
            {"noise_sigma_mm", g.noise_sigma},
            {"standoff_mm", g.standoff},
            {"max_depth_mm", g.max_depth},
            {"max_attempts_per_point", g.max_attempts_per_point},
            {"probe_mode", g.probe_mode == eval::ProbeMode::kExact ? "exact" : "dexel"},
            {"sampling", "atc::random (mt19937_64, libstdc++-identical transforms)"}}},
          {"nominal_surfaces",
           {{"cuboid_floor",
             {{"centre_K_mm", Vec(s.floor.centre_K)},
              {"length_x_mm", s.floor.length_x},
              {"length_y_mm", s.floor.length_y},
              {"margin_mm", s.floor.margin}}},
            {"half_sphere",
             {{"centre_K_mm", Vec(s.hemisphere.centre_K)},
              {"radius_mm", s.hemisphere.radius},
              {"max_polar_angle_rad", s.hemisphere.max_polar_angle}}}}}};
}

}  // namespace

TrialSetup MakeTrialSetup(const ExperimentConfig& config, control::Mode mode) {
  TrialSetup s;
  s.stage.dynamics.time_constant_s = config.stage_time_constant_s;
  s.stage.dynamics.max_acceleration = config.stage_max_accel_mm_per_s2;
  s.camera.rate_hz = config.camera_rate_hz;
  s.camera.latency_s = config.camera_latency_s;
  s.camera.position_noise_mm = config.camera_noise_mm;
  s.camera.rotation_noise_rad = config.camera_rotation_noise_rad;
  s.pipeline.mode = mode;
  s.pipeline.controller.radius_mm = config.burr_radius_mm;
  s.pipeline.recover_hold_s = 0.02;
  s.pipeline.tracker_timeout_s = 0.25;
  s.pipeline.pcm.release_band_mm = config.pcm_release_band_mm;
  s.pipeline.smoothing.amplitude_mm = config.sm_amplitude_mm;
  s.pipeline.smoothing.frequency_hz = config.sm_frequency_hz;
  // SAM's region is the trial's stock (trial.cc); its push must reach a step.
  s.pipeline.sam.SetStep(config.sam_step_mm);
  s.pipeline.sam.feed_mm_per_s = config.sam_feed_mm_per_s;
  s.task.burr_radius_mm = config.burr_radius_mm;
  s.task.finishing_passes = config.finishing_passes;
  s.spindle.spin_up_s = config.spin_up_s;
  s.spindle.spin_down_s = config.spin_down_s;
  s.spindle.dead_time_s = config.dead_time_s;
  s.block.resolution = config.resolution_mm;
  s.cut.tolerance_mm = config.cut_tolerance_mm;
  s.digitizer.min_points = config.min_points;
  s.digitizer.max_points = config.max_points;
  s.digitizer.noise_sigma = config.pointer_sigma_mm;
  s.floor.margin = config.floor_margin_mm;
  s.hemisphere.max_polar_angle = config.half_sphere_max_polar_deg * M_PI / 180.0;
  s.pipeline.prediction = config.prediction;
  s.device = config.device;
  s.handheld = TrialHandheldOptions();
  return s;
}

json TrialSetupJson(const TrialSetup& s) {
  json j = {{"pipeline", PipelineJson(s.pipeline)},
            {"milling_task",
             {{"burr_radius_mm", s.task.burr_radius_mm},
              {"pocket_half_width_mm", s.task.pocket_half_width_mm},
              {"pocket_depth_mm", s.task.pocket_depth_mm},
              {"sphere_radius_mm", s.task.sphere_radius_mm},
              {"clearance_mm", s.task.clearance_mm},
              {"max_segment_mm", s.task.max_segment_mm},
              {"finishing_passes", s.task.finishing_passes}}}};
  j.update(HardwareJson(s));
  j.update(MeasurementJson(s));
  j["device"] = TrialDeviceJson(s);
  return j;
}

}  // namespace atc::experiment::internal
