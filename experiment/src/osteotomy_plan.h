#pragma once
// The osteotomy plan's JSON text compiled into the library (generated source).

#include <string_view>

namespace atc::experiment::internal {

/// datasets/plans/femoral_neck_osteotomy.json as it was at configure time.
std::string_view EmbeddedOsteotomyPlanJson();

}  // namespace atc::experiment::internal
