#pragma once
/// @file `atc eval mesh`: a digitised cloud against its plan's mesh.

#include <CLI/CLI.hpp>

namespace atc::app {

/// Adds the `mesh` subcommand to the `eval` subcommand.
void AddEvalMeshCommand(CLI::App& eval);

}  // namespace atc::app
