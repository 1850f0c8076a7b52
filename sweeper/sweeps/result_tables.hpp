#pragma once
// The results table (Store::results_table) in the forms `granudamp results` prints and
// the API serves. Column names are the view's, unchanged (results_view). Each cell keeps
// the type the store gave it (results::Cell) until one of these writes it: a REAL becomes
// text once, here, in its shortest round-trip form, and nothing parses it back.
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "results/store.hpp"

namespace granudamp::sweeper {

using Table = results::JobResults::Table;
using Cell = results::Cell;

// RFC 4180: a header line, then one line per row; an integer whole, a REAL in its
// shortest round-trip text, NULL an empty field.
std::string to_csv(const Table& table);
// One JSON array of row objects: an integer or a REAL as a JSON number, text as a
// string, NULL as null.
nlohmann::json to_json(const Table& table);
// Aligned columns for a terminal: REALs to 6 significant digits, integers whole, NULL as
// "-"; a column of numbers right-aligned.
std::string to_text(const Table& table);

// The table with only `columns`, in that order; names it lacks are left out.
Table select_columns(const Table& table, const std::vector<std::string>& columns);

// A JSON value as a cell (a row of to_json read back, a history entry): null, an integer,
// a number, a string; anything else as its JSON text.
Cell cell_of(const nlohmann::json& value);
// The number a cell holds, if it holds one.
std::optional<double> number_of(const Cell& cell);

}  // namespace granudamp::sweeper
