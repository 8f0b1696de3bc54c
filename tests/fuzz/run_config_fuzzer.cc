// atc::app::ParseRunConfig (app/run_config.h): the --config file of `atc run`.
// What parses is valid where `atc run` puts it: the pipeline, loop, camera,
// OpenIGTLink and SocketCAN options built from it pass their Validate(), and
// the canonical form (FormatRunConfig) parses back to the same config.
#include <cstddef>
#include <cstdint>
#include <string>

#include "atc/common/error.h"
#include "atc/hw/socketcan_transport.h"
#include "atc/hw/tracking/igtl_tracker_source.h"
#include "atc/hw/tracking/simulated_camera.h"
#include "atc/pipeline/atc_pipeline.h"
#include "atc/pipeline/loop_runner.h"

#include "fuzz_util.h"
#include "run_config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using atc::app::RunConfig;
  RunConfig config;
  try {
    config = atc::app::ParseRunConfig(atc::fuzz::AsText(data, size), "fuzz.json");
  } catch (const atc::Error&) {
    return 0;
  }
  // Each Validate() throws (a finding: uncaught) if an invalid value got through;
  // the mapping is the one of app/cmd_run.cc.
  atc::pipeline::PipelineOptions po;
  po.mode = config.mode;
  po.controller.radius_mm = config.radius_mm;
  atc::app::ApplyChecks(config.checks, &po);
  po.Validate();
  atc::pipeline::LoopOptions lo;
  lo.period_s = config.period_s;
  lo.Validate();
  atc::hw::SimulatedCameraOptions co;
  co.rate_hz = config.camera.rate_hz;
  co.latency_s = config.camera.latency_s;
  co.position_noise_mm = config.camera.noise_mm;
  co.Validate();
  atc::hw::IgtlTrackerOptions io;
  io.host = config.tracker == atc::app::TrackerBackend::kIgtl ? config.igtl_host : "localhost";
  io.port = config.tracker == atc::app::TrackerBackend::kIgtl ? config.igtl_port : 18944;
  io.bodies = {{config.igtl_device, atc::pipeline::TrackedBody::kDevice},
               {config.igtl_bone, atc::pipeline::TrackedBody::kBone}};
  io.Validate();
  if (config.motors == atc::app::MotorBackend::kSocketCan) {
    atc::hw::SocketCanOptions so;
    so.interface = config.can_interface;
    so.Validate();
  } else {
    FUZZ_CHECK(config.can_interface.empty());
  }
  FUZZ_CHECK(!config.constraints.empty());
  for (const std::string& c : config.constraints) FUZZ_CHECK(!c.empty());
  FUZZ_CHECK(config.tracker != atc::app::TrackerBackend::kSim || !config.hand.empty());
  FUZZ_CHECK(!config.telemetry.empty());
  FUZZ_CHECK(!config.calibration || !config.calibration->empty());
  FUZZ_CHECK(!config.stage_config || !config.stage_config->empty());

  // Round trip: the canonical form holds every field.
  const std::string canonical = atc::app::FormatRunConfig(config);
  RunConfig again;
  try {
    again = atc::app::ParseRunConfig(canonical, "fuzz.json");
  } catch (const atc::Error& e) {
    std::fprintf(stderr, "the canonical form does not parse: %s\n%s\n", e.what(),
                 canonical.c_str());
    std::abort();
  }
  FUZZ_CHECK(again == config);
  FUZZ_CHECK(atc::app::FormatRunConfig(again) == canonical);
  return 0;
}
