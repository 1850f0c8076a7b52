#pragma once
// Reading the files users and the project provide: scene and sweep files, and the JSON
// Schemas in schemas/ (one copy of these two rules for every loader).
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace granudamp::jsonschema {
class Validator;
struct Violation;
}  // namespace granudamp::jsonschema

namespace granudamp::io {

// Where the schemas are: $GRANUDAMP_SCHEMA_DIR if set, else the build's source tree.
std::string schema_dir();

// The whole file as text; Error("", "cannot read <what> <file> ...") if it is not a
// readable regular file.
std::string read_text(const std::filesystem::path& file, std::string_view what);

// The validator of schemas/<name>.schema.json in schema_dir(), loaded once per directory
// (thread-safe); Error("", ...) naming the file if it is missing or unusable.
const jsonschema::Validator& schema_validator(const std::string& name);

// Violations as one message: the first one's text, then a line "POINTER: text" for each
// further one (the form an Error with the first one's pointer prints well).
std::string violations_text(const std::vector<jsonschema::Violation>& violations);

}  // namespace granudamp::io
