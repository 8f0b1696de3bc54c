#pragma once
/// @file `atc eval study`: a real experiment's scans to Tables 1 and 2 and the report.

#include <CLI/CLI.hpp>

namespace atc::app {

/// Adds the `study` subcommand to the `eval` subcommand.
void AddEvalStudyCommand(CLI::App& eval);

}  // namespace atc::app
