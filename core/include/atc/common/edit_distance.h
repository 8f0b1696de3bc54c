#pragma once
// The Levenshtein distance, for "did you mean" answers to a mistyped name
// (a subcommand of the command line, a field of a config file).
#include <cstddef>
#include <string_view>

namespace atc {

/// Insertions, deletions and substitutions that turn `a` into `b`.
std::size_t EditDistance(std::string_view a, std::string_view b);

}  // namespace atc
