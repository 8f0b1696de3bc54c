#pragma once
// Validators of the command line whose messages read well: CLI11's
// PositiveNumber prints its range with DBL_MIN and DBL_MAX in full
// (300-digit bounds), and a shard's refusal is ParseShard's own.

#include <string>

#include <CLI/CLI.hpp>

#include "atc/common/error.h"
#include "atc/experiment/runner.h"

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

/// --shard K/N of `atc experiment` and `atc study`: the message of
/// experiment::ParseShard ("shard '2-8': expected K/N, e.g. 2/8") when it
/// refuses the text.
inline CLI::Validator ShardValidator() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        try {
          experiment::ParseShard(text);
        } catch (const Error& e) {
          return e.what();
        }
        return "";
      },
      "K/N");
}

}  // namespace atc::app
