#pragma once
// The one reader of JSON text that users and clients send (scene, sweep and optimisation
// files, HTTP bodies), and the one conversion of a JSON number to an integer. Whatever
// the text, these refuse with a granudamp::Error naming where it is wrong; they never
// crash, wrap around or keep the last of two equal keys.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace granudamp::io {

// Deeper documents are refused while they are read. Every document of the project nests
// fewer than 10 levels; the limit keeps the recursive parts of nlohmann-json (dump, copy,
// comparison) far from the stack's end for any text.
inline constexpr int kMaxJsonDepth = 64;

// `text` as JSON, refused with Error(pointer, message) for: malformed JSON (pointer "",
// line and column in the message), a key repeated in one object, nesting deeper than
// kMaxJsonDepth, and a number beyond a double's range (1e400). `origin` names the text in
// messages ("scene file a.json", "the request body").
nlohmann::json read_json(std::string_view text, std::string_view origin);
// The same, keeping every object's keys in the order written.
nlohmann::ordered_json read_ordered_json(std::string_view text, std::string_view origin);

// A JSON value as a message shows it: compact JSON (an invalid UTF-8 byte as U+FFFD),
// echoed (engine/error.hpp): a value of a megabyte is shown by its first characters.
std::string echoed_json(const nlohmann::json& value);
// A value's words in a message: "an object", "an array", "true (a boolean)", else the
// value as echoed_json shows it ("\"auto\"", 2.5).
std::string value_words(const nlohmann::json& value);

// `value` (the number at `pointer`) as an integer from `lowest` to `highest`, or
// an Error at `pointer` that accepts "an integer from lowest to highest": a fraction, an
// infinity or a number out of range is refused, never rounded or wrapped.
std::int64_t checked_integer(const nlohmann::json& value, const std::string& pointer,
                             std::int64_t lowest, std::int64_t highest);
// The same for unsigned values up to `highest` (seeds).
std::uint64_t checked_unsigned(const nlohmann::json& value, const std::string& pointer,
                               std::uint64_t highest);

}  // namespace granudamp::io
