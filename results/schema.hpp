#pragma once
// The store's schema as an ordered list of migration steps (docs/results.md). Step N takes
// a file from PRAGMA user_version N-1 to N; Store applies each missing step in its own
// transaction when it opens a file. A shipped step is never edited: a change to the
// schema is a new step at the end (tests/results_store_test.cpp keeps a frozen copy of
// version 1 to hold this).
#include <span>
#include <string>
#include <string_view>

namespace granudamp::results::schema {

struct Migration {
  int version;               // user_version after this step
  std::string_view summary;  // what the step does, for error messages
  std::string_view sql;      // one or more statements, run with foreign_keys off
};

// Versions 1, 2, ... in order, without gaps.
std::span<const Migration> migrations();

// SQL that drops results_view and makes it again from the field list (results/fields.hpp).
std::string results_view_from_field_list();

}  // namespace granudamp::results::schema
