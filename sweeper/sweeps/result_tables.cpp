#include "sweeper/sweeps/result_tables.hpp"

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <variant>

#include "results/statement.hpp"

namespace granudamp::sweeper {
namespace {

using nlohmann::json;

// A column is numeric when every value it has is a number.
std::vector<bool> numeric_columns(const Table& table) {
  std::vector<bool> numeric(table.columns.size(), true);
  for (const auto& row : table.rows) {
    for (std::size_t c = 0; c < row.size() && c < numeric.size(); ++c) {
      if (std::holds_alternative<std::string>(row[c])) numeric[c] = false;
    }
  }
  return numeric;
}

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (const char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + '"';
}

// The cell as CSV writes it; NULL is "".
void append_csv(std::string& out, const Cell& cell) {
  if (const auto* i = std::get_if<std::int64_t>(&cell)) {
    out += std::to_string(*i);
  } else if (const auto* d = std::get_if<double>(&cell)) {
    out += results::round_trip_text(*d);
  } else if (const auto* s = std::get_if<std::string>(&cell)) {
    out += csv_field(*s);
  }
}

std::string short_text(const Cell& cell) {
  if (const auto* i = std::get_if<std::int64_t>(&cell)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&cell)) {
    char out[32];
    std::snprintf(out, sizeof out, "%.6g", *d);
    return out;
  }
  if (const auto* s = std::get_if<std::string>(&cell)) return *s;
  return "-";
}

}  // namespace

std::string to_csv(const Table& table) {
  std::string out;
  for (std::size_t c = 0; c < table.columns.size(); ++c) {
    if (c > 0) out += ',';
    out += csv_field(table.columns[c]);
  }
  out += "\r\n";
  for (const auto& row : table.rows) {
    for (std::size_t c = 0; c < row.size(); ++c) {
      if (c > 0) out += ',';
      append_csv(out, row[c]);
    }
    out += "\r\n";
  }
  return out;
}

nlohmann::json to_json(const Table& table) {
  json rows = json::array();
  for (const auto& row : table.rows) {
    json object = json::object();
    for (std::size_t c = 0; c < row.size() && c < table.columns.size(); ++c) {
      json& value = object[table.columns[c]];
      std::visit(
          [&value](const auto& v) {
            if constexpr (std::is_same_v<std::decay_t<decltype(v)>, std::monostate>) {
              value = nullptr;
            } else {
              value = v;
            }
          },
          row[c]);
    }
    rows.push_back(std::move(object));
  }
  return rows;
}

std::string to_text(const Table& table) {
  std::vector<std::vector<std::string>> cells;
  cells.push_back(table.columns);
  for (const auto& row : table.rows) {
    std::vector<std::string> line;
    for (const Cell& value : row) line.push_back(short_text(value));
    cells.push_back(std::move(line));
  }
  std::vector<std::size_t> width(table.columns.size(), 0);
  for (const auto& line : cells) {
    for (std::size_t c = 0; c < line.size() && c < width.size(); ++c) {
      width[c] = std::max(width[c], line[c].size());
    }
  }
  const std::vector<bool> numeric = numeric_columns(table);
  std::string out;
  for (const auto& line : cells) {
    std::string text;
    for (std::size_t c = 0; c < line.size() && c < width.size(); ++c) {
      const std::string pad(width[c] - line[c].size(), ' ');
      if (c) text += "  ";
      text += numeric[c] ? pad + line[c] : line[c] + pad;  // numbers right-aligned
    }
    while (!text.empty() && text.back() == ' ') text.pop_back();
    out += text + "\n";
  }
  return out;
}

Table select_columns(const Table& table, const std::vector<std::string>& columns) {
  std::vector<std::size_t> keep;
  Table out;
  for (const std::string& name : columns) {
    const auto it = std::find(table.columns.begin(), table.columns.end(), name);
    if (it == table.columns.end()) continue;
    keep.push_back(static_cast<std::size_t>(it - table.columns.begin()));
    out.columns.push_back(name);
  }
  for (const auto& row : table.rows) {
    std::vector<Cell> selected;
    for (std::size_t c : keep) selected.push_back(c < row.size() ? row[c] : Cell{});
    out.rows.push_back(std::move(selected));
  }
  return out;
}

Cell cell_of(const nlohmann::json& value) {
  if (value.is_null()) return std::monostate{};
  if (value.is_number_integer()) return value.get<std::int64_t>();
  if (value.is_number()) return value.get<double>();
  if (value.is_string()) return value.get<std::string>();
  return value.dump();
}

std::optional<double> number_of(const Cell& cell) {
  if (const auto* i = std::get_if<std::int64_t>(&cell)) return static_cast<double>(*i);
  if (const auto* d = std::get_if<double>(&cell)) return *d;
  return std::nullopt;
}

}  // namespace granudamp::sweeper
