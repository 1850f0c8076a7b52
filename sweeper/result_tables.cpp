#include "sweeper/result_tables.hpp"

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>

namespace granudamp::sweeper {
namespace {

using nlohmann::json;

// The number `text` spells as JSON, if it is one.
std::optional<json> as_number(const std::string& text) {
  json value = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (value.is_discarded() || !value.is_number()) return std::nullopt;
  return value;
}

std::vector<bool> numeric_columns(const Table& table) {
  std::vector<bool> numeric(table.columns.size(), true);
  for (const auto& row : table.rows) {
    for (std::size_t c = 0; c < row.size() && c < numeric.size(); ++c) {
      if (row[c] && !as_number(*row[c])) numeric[c] = false;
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

std::string short_number(const std::string& text) {
  const std::optional<json> number = as_number(text);
  if (!number || number->is_number_integer() || number->is_number_unsigned()) return text;
  char out[32];
  std::snprintf(out, sizeof out, "%.6g", number->get<double>());
  return out;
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
      if (row[c]) out += csv_field(*row[c]);
    }
    out += "\r\n";
  }
  return out;
}

nlohmann::json to_json(const Table& table) {
  const std::vector<bool> numeric = numeric_columns(table);
  json rows = json::array();
  for (const auto& row : table.rows) {
    json object = json::object();
    for (std::size_t c = 0; c < row.size() && c < table.columns.size(); ++c) {
      const std::string& name = table.columns[c];
      if (!row[c]) {
        object[name] = nullptr;
      } else if (numeric[c]) {
        object[name] = *as_number(*row[c]);
      } else {
        object[name] = *row[c];
      }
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
    for (const auto& value : row) line.push_back(value ? short_number(*value) : "-");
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
    std::vector<std::optional<std::string>> selected;
    for (std::size_t c : keep) selected.push_back(c < row.size() ? row[c] : std::nullopt);
    out.rows.push_back(std::move(selected));
  }
  return out;
}

}  // namespace granudamp::sweeper
