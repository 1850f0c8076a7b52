#pragma once
// A description (a sweep's, an optimisation's) read once from its text: what
// parse_sweep and parse_optimisation take, and what the HTTP API parses a request body
// into and hands down, so that a body is parsed once and checked against its schema once
// (by parse_sweep / parse_optimisation). sweep.cpp defines these.
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "engine/error.hpp"

namespace granudamp::sweeper {

struct DescriptionJson {
  nlohmann::json doc;
  // The keys in the order written (`set` is applied so); null where the document was
  // parsed without its order (a request body, whose parse is the server's): its readers
  // then take doc's (keys sorted), once the schema check has passed, so that a body of
  // 100,000 keys is refused by the schema before any ordered copy (linear per key) is made.
  nlohmann::ordered_json ordered;
  // `ordered`, or doc's keys sorted where it is null.
  nlohmann::ordered_json in_order() const {
    return ordered.is_null() ? nlohmann::ordered_json(doc) : ordered;
  }
};
// Both forms of `json_text`, from one parse (doc is converted from the ordered form);
// InvalidDescription naming `origin` for malformed JSON.
DescriptionJson parse_description_json(std::string_view json_text, std::string_view origin);
// A document already parsed, with its keys in order, or without (a request body).
DescriptionJson description_of(nlohmann::ordered_json ordered);
DescriptionJson description_of(nlohmann::json doc);
// InvalidDescription with every violation of schemas/<schema>.schema.json, the first one's
// pointer in front.
void check_against_schema(const nlohmann::json& doc, const std::string& schema);

}  // namespace granudamp::sweeper
