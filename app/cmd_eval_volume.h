#pragma once
/// @file `atc eval volume`: overcut and undercut volume of a scan mesh.

#include <CLI/CLI.hpp>

namespace atc::app {

/// Adds the `volume` subcommand to the `eval` subcommand.
void AddEvalVolumeCommand(CLI::App& eval);

}  // namespace atc::app
