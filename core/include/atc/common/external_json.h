#pragma once
/// @file
/// Parsing with the one JSON library of the toolkit (nlohmann::json); the
/// fields are then read with JsonFields (json_fields.h). It gives every reader
/// two guarantees: only atc::Error leaves the parser, and nesting is bounded.
/// nlohmann's parser is iterative, but its dump() recurses once per level, so
/// a 400 KB file of brackets printed in an error message overflowed the stack
/// (tests/fuzz/regressions/stage_config).

#include <string>
#include <string_view>

#include "atc/common/error.h"

namespace atc {

/// Deepest nesting accepted in a JSON document.
inline constexpr int kMaxJsonDepth = 256;

/// Parses `text` as one JSON document with `Json` (nlohmann::json).
/// @param what the message prefix after the source, e.g. "malformed JSON".
/// @throws atc::Error "<source>: <what>: <library message>" for any library
///         error (syntax, a number out of double range, ...), and
///         "<source>: <what>: nesting deeper than 256 levels".
template <typename Json>
Json ParseExternalJson(std::string_view text, const std::string& source_name,
                       const char* what = "invalid JSON") {
  struct TooDeep {};
  const auto limit = [](int depth, typename Json::parse_event_t event, Json&) {
    // `depth` is the level of the container being opened (0 for the root).
    if ((event == Json::parse_event_t::object_start || event == Json::parse_event_t::array_start) &&
        depth >= kMaxJsonDepth) {
      throw TooDeep{};
    }
    return true;
  };
  try {
    return Json::parse(text.begin(), text.end(), limit);
  } catch (const TooDeep&) {
    ATC_THROW_UNLESS(false, source_name << ": " << what << ": nesting deeper than " << kMaxJsonDepth
                                        << " levels");
  } catch (const typename Json::exception& e) {
    ATC_THROW_UNLESS(false, source_name << ": " << what << ": " << e.what());
  }
  return Json();
}

}  // namespace atc
