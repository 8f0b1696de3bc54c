#pragma once
// Invariants of a point cloud read by atc::eval (cloud_ply, cloud_text and
// cloud_pcd targets).
#include "atc/eval/cloud_io.h"

#include "fuzz_util.h"

namespace atc::fuzz {

inline void CheckCloud(const eval::PointCloud& cloud, const eval::CloudReadOptions& options) {
  FUZZ_CHECK(cloud.points_mm.allFinite());
  FUZZ_CHECK(options.skip_non_finite || cloud.skipped.empty());
  FUZZ_CHECK(!cloud.format.empty());
}

}  // namespace atc::fuzz
