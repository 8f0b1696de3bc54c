// atc::calibration::CalibrationFromJson (core/include/atc/calibration/
// calibration_file.h). What loads must pass the save-side validation and read
// back unchanged (CalibrationToJson is what `atc calibrate` writes).
#include <cstddef>
#include <cstdint>

#include "atc/calibration/calibration_file.h"
#include "atc/common/error.h"

#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using atc::calibration::CalibrationData;
  CalibrationData d;
  try {
    d = atc::calibration::CalibrationFromJson(atc::fuzz::AsText(data, size), "fuzz.json");
  } catch (const atc::Error&) {
    return 0;
  }
  FUZZ_CHECK(d.burr_radius_mm > 0 && d.burr_radius_mm <= atc::kMaxBurrRadiusMm);
  // Load and save validate alike: a file that loads can be written again.
  std::string text;
  try {
    text = atc::calibration::CalibrationToJson(d);
  } catch (const atc::Error& e) {
    std::fprintf(stderr, "a loaded calibration does not save: %s\n", e.what());
    std::abort();
  }
  const CalibrationData again = atc::calibration::CalibrationFromJson(text, "saved.json");
  FUZZ_CHECK(again.X_CD.rotation() == d.X_CD.rotation());
  FUZZ_CHECK(again.X_CD.translation() == d.X_CD.translation());
  FUZZ_CHECK(again.p_DH_D == d.p_DH_D && again.homing_offsets_mm == d.homing_offsets_mm);
  FUZZ_CHECK(again.registration_rms_mm == d.registration_rms_mm);
  FUZZ_CHECK(again.pivot_rms_mm == d.pivot_rms_mm && again.burr_radius_mm == d.burr_radius_mm);
  FUZZ_CHECK(again.created == d.created);
  return 0;
}
