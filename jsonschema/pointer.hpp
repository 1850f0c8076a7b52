#pragma once
// JSON pointers (RFC 6901) as strings: the one set of helpers the validator, the scene
// loader and the sweeper use to build, split and compare them.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace granudamp::jsonschema {

// `parent` extended by the field `token`, escaped (~ as ~0, / as ~1).
std::string child_pointer(const std::string& parent, std::string_view token);
// `parent` extended by the array index `index`.
std::string child_pointer(const std::string& parent, std::size_t index);
// The unescaped tokens of `pointer`, outermost first ("" has none); nullopt if it is not
// a well-formed pointer.
std::optional<std::vector<std::string>> split_pointer(std::string_view pointer);
// The array index a token names: decimal digits without a leading zero; nullopt else.
std::optional<std::size_t> array_index(std::string_view token);
// True when `pointer` is `prefix` or lies inside it ("/a/b" is within "/a", "/ab" is not).
bool is_within(std::string_view pointer, std::string_view prefix);
// The pointer of the enclosing value ("" for a top-level field and for "").
std::string_view parent_of(std::string_view pointer);

}  // namespace granudamp::jsonschema
