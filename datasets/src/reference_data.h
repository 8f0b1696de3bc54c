#pragma once
/// @file The reference CSV texts and the shipped plans compiled into the
/// library (generated source).

#include <span>
#include <string_view>

namespace atc::datasets::internal {

/// datasets/reference/table1_cuboid.csv as it was at configure time.
std::string_view EmbeddedTable1Csv();
/// datasets/reference/table2_half_sphere.csv as it was at configure time.
std::string_view EmbeddedTable2Csv();

/// One of datasets/plans/*.json as it was at configure time.
struct EmbeddedPlan {
  std::string_view name;  ///< The file stem, e.g. "cuboid_pocket".
  std::string_view json;
};
/// Every shipped plan, by file name.
std::span<const EmbeddedPlan> EmbeddedPlans();

}  // namespace atc::datasets::internal
