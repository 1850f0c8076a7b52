#pragma once
// What parse_sweep and parse_optimisation share in reading a description (internal to
// sweeper/; sweep.cpp defines these).
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace granudamp::sweeper {

struct DescriptionJson {
  nlohmann::json doc;
  nlohmann::ordered_json ordered;  // keys in the order written: `set` is applied so
};
// Both forms of `json_text`; InvalidDescription naming `origin` for malformed JSON.
DescriptionJson parse_description_json(std::string_view json_text, std::string_view origin);
// InvalidDescription with every violation of schemas/<schema>.schema.json, the first one's
// pointer in front.
void check_against_schema(const nlohmann::json& doc, const std::string& schema);

}  // namespace granudamp::sweeper
