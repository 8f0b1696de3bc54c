// atc::eval::ReadPointCloud on .pcd files (PCL's PCDReader plus the toolkit's
// checks, eval/src/cloud_io/pcd_reader.cc): ascii, binary and
// binary_compressed. skip_non_finite is on so that clouds with NaN get as far
// as the decoding of every point.
#include <cstddef>
#include <cstdint>

#include "atc/common/error.h"
#include "atc/eval/cloud_io.h"

#include "cloud_check.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static atc::fuzz::ScratchFile file("cloud_pcd", ".pcd");
  const auto& path = file.Write(data, size);
  const atc::eval::CloudReadOptions options{.skip_non_finite = true};
  try {
    atc::fuzz::CheckCloud(atc::eval::ReadPointCloud(path, options), options);
  } catch (const atc::Error&) {
  }
  return 0;
}
