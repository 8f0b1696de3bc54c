#pragma once
// The message of the atc::Error that a call throws, or "no error" when it
// throws none: the one helper of the tests that compare error wording (other
// exceptions propagate and fail the test).

#include <string>
#include <utility>

#include "atc/common/error.h"

namespace atc::testing {

template <typename F>
std::string ErrorOf(F&& call) {
  try {
    std::forward<F>(call)();
  } catch (const ::atc::Error& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace atc::testing
