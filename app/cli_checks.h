#pragma once
// Validators of the command line whose messages read well: CLI11's
// PositiveNumber prints its range with DBL_MIN and DBL_MAX in full
// (300-digit bounds).

#include <string>

#include <CLI/CLI.hpp>

namespace atc::app {

/// A number > 0: "must be > 0, got -3".
inline CLI::Validator PositiveValue() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        double v = 0;
        if (!CLI::detail::lexical_cast(text, v)) return "'" + text + "' is not a number";
        return v > 0 ? std::string() : "must be > 0, got " + text;
      },
      "POSITIVE", "POSITIVE");
}

}  // namespace atc::app
