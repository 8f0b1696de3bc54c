#pragma once
// Internals shared by the cloud readers.

#include <string>
#include <string_view>

#include "atc/eval/cloud_io.h"

namespace atc::eval::internal {

/// Millimetres per file unit.
inline double UnitScale(LengthUnit unit) { return unit == LengthUnit::kMetre ? 1000.0 : 1.0; }

/// Reads a PCD file through PCL (see cloud_io.h for the ASCII validation).
PointCloud ReadPcdCloud(const std::string& path, const CloudReadOptions& options);

}  // namespace atc::eval::internal
