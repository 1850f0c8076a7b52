#pragma once
// Reading the files users and the project provide: scene and sweep files, and the JSON
// Schemas in schemas/ (one copy of these two rules for every loader); and writing the
// files a run leaves (one rule: never half a file).
#include <exception>
#include <filesystem>
#include <string>
#include <string_view>

#include "engine/error.hpp"

namespace granudamp::jsonschema {
class Validator;
}  // namespace granudamp::jsonschema

namespace granudamp::io {

// Where the schemas are: $GRANUDAMP_SCHEMA_DIR if set, else the build's source tree.
std::string schema_dir();

// The whole file as text; Error("", "cannot read <what> <file> ...") if it is not a
// readable regular file.
std::string read_text(const std::filesystem::path& file, std::string_view what);

// Writes `text` to `file` as a whole or not at all: into FILE.partial beside it, renamed
// over FILE once every byte is on disk, so a reader (or a previous run's FILE) never sees
// half of it. Error("", "cannot write FILE: <the system's reason>") when the disk is full
// or the directory is not writable; FILE is then as it was, and the .partial is removed.
void write_text(const std::filesystem::path& file, std::string_view text);

// The validator of schemas/<name>.schema.json in schema_dir(), loaded once per directory
// (thread-safe); unusable_schema's Error if it is missing or unusable.
const jsonschema::Validator& schema_validator(const std::string& name);

// The error for an installed schema `file` (schemas/<name>.schema.json) that could not be
// loaded because of `e`: kind failed (the installation's fault, never the input's), a first
// field naming the file and GRANUDAMP_SCHEMA_DIR, then `e` as the cause: its own fields
// where it is a granudamp::Error (missing, not JSON: the reader's position), else its text
// as one field (the schema validator, which knows no granudamp::Error, refused the schema).
Error unusable_schema(const std::filesystem::path& file, const std::string& name,
                      const std::exception& e);

}  // namespace granudamp::io
