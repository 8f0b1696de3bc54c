#pragma once
/// @file
/// Tokenizing helpers shared by the text readers of meshes (OBJ, OFF, PLY) and
/// point clouds (PLY, PCD): one definition of what a blank and a number are.

#include <string_view>
#include <vector>

namespace atc {

/// The tokens of `line` separated by blanks (space, tab, carriage return), as
/// views into `line`. Empty when the line is blank.
std::vector<std::string_view> SplitBlanks(std::string_view line);

/// Parses the whole token as a double in std::from_chars syntax ("nan" and
/// "inf" included) with an optional leading '+'. False for an empty token, a
/// token with characters left over, or a value out of the double range.
bool ParseDoubleToken(std::string_view token, double* value);

}  // namespace atc
