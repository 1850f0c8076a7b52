// GET /v1/sweeps/{id}/columns (docs/api.md): a whole sweep in one compact answer, column
// by column, for pages that list and plot thousands of jobs. A column is an array with an
// element per job, so the answer has each field name once rather than once per job.
#include <algorithm>
#include <string>
#include <vector>

#include "server/route_tables.hpp"

namespace granudamp::server {
namespace {

// Each scalar is a join of the store's query; a page asks for a few at a time.
constexpr std::size_t kMaxScalars = 16;

// "a,b,c" -> {a, b, c}, each name once, in the order first given.
std::vector<std::string> names_in(const std::string& list) {
  std::vector<std::string> names;
  std::size_t begin = 0;
  while (begin <= list.size()) {
    const std::size_t end = std::min(list.find(',', begin), list.size());
    const std::string name = list.substr(begin, end - begin);
    if (name.empty()) {
      throw invalid_parameter("scalars", "scalars=" + list + " has an empty name",
                              "names separated by commas, e.g. transmissibility_dB");
    }
    if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
    begin = end + 1;
  }
  if (names.size() > kMaxScalars) {
    throw Problem(400, "invalid-parameter", "Invalid query parameter",
                  "scalars=" + list + " names " + std::to_string(names.size()) +
                      " scalars; at most " + std::to_string(kMaxScalars) + " are answered at once",
                  {{"", "scalars", "at most " + std::to_string(kMaxScalars) + " names"}});
  }
  return names;
}

template <typename T>
json column(const std::vector<std::optional<T>>& values) {
  json out = json::array();
  for (const std::optional<T>& v : values) out.push_back(v ? json(*v) : json(nullptr));
  return out;
}

json named_columns(const auto& columns, const char* key) {
  json out = json::array();
  for (const auto& [name, values] : columns)
    out.push_back({{key, name}, {"values", column(values)}});
  return out;
}

}  // namespace

void get_sweep_columns(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  StorePool::Lease store = ctx.stores.get();
  const std::int64_t sweep_id = sweep_or_404(*store, path_id(req, 1, "sweep")).sweep_id;
  const std::vector<std::string> wanted = req.has_param("scalars")
                                              ? names_in(req.get_param_value("scalars"))
                                              : std::vector<std::string>{};
  const results::SweepColumns c = store->results().sweep_columns(sweep_id, wanted);
  // A name no result has is a typo, unless there are no results yet to tell by.
  for (const std::string& name : wanted) {
    if (c.scalar_names.empty() ||
        std::binary_search(c.scalar_names.begin(), c.scalar_names.end(), name)) {
      continue;
    }
    std::string accepted;
    for (const std::string& n : c.scalar_names) accepted += (accepted.empty() ? "" : ", ") + n;
    throw invalid_parameter("scalars", echoed(name) + " is not a scalar of this sweep's results",
                            accepted);
  }
  send_json(res, 200,
            {{"sweep_id", sweep_id},
             {"jobs", c.job_id.size()},
             {"columns",
              {{"id", c.job_id},
               {"index", c.job_index},
               {"repeat", c.repeat},
               {"status", c.status},
               {"attempts", c.attempts},
               {"reused_from", column(c.reused_from)},
               {"error", column(c.error)},
               {"wall_time_s", column(c.wall_time_s)},
               {"warnings", column(c.warnings)}}},
             {"parameters", named_columns(c.parameters, "path")},
             {"scalars", named_columns(c.scalars, "name")},
             {"scalar_names", c.scalar_names}},
            -1);
}

}  // namespace granudamp::server
