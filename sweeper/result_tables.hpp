#pragma once
// The results table (Store::results_table) in the forms `granudamp results` prints and
// the API will serve. Column names are the view's, unchanged (results_view).
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "results/store.hpp"

namespace granudamp::sweeper {

using Table = results::JobResults::Table;

// RFC 4180: a header line, then one line per row; NULL is an empty field.
std::string to_csv(const Table& table);
// One JSON array of row objects. A column whose every value reads as a JSON number gives
// numbers, any other strings; NULL is null.
nlohmann::json to_json(const Table& table);
// Aligned columns for a terminal: numbers to 6 significant digits (integers whole), NULL
// as "-".
std::string to_text(const Table& table);

// The table with only `columns`, in that order; names it lacks are left out.
Table select_columns(const Table& table, const std::vector<std::string>& columns);

}  // namespace granudamp::sweeper
