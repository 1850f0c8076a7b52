// The optimisation endpoints of /v1 (docs/optimise.md): submit, list, follow and cancel
// design optimisations. The server's optimiser thread runs them (api_server.cpp).
#include <filesystem>

// Before httplib.h: <resolv.h>, which it includes, defines a macro _res that breaks
// Eigen (a parameter of that name), which the engine headers include.
#include "sweeper/optimise/optimisation.hpp"
#include "sweeper/planning/plan_estimate.hpp"
#include "engine/error.hpp"
#include "server/http_support.hpp"
#include "server/route_tables.hpp"

namespace granudamp::server {
namespace {

results::OptimisationRecord optimisation_or_404(results::Store& store, std::int64_t id) {
  std::optional<results::OptimisationRecord> record = store.optimisations().optimisation(id);
  if (!record) {
    throw Problem(404, "not-found", "No such optimisation",
                  "there is no optimisation " + std::to_string(id));
  }
  return *record;
}

json optimisation_document(results::Store& store, std::int64_t id, bool with_history) {
  json doc = json::parse(sweeper::optimisation_json(store, id));
  if (!with_history) doc.erase("history");
  doc["links"] = {{"self", "/v1/optimisations/" + std::to_string(id)}};
  return doc;
}

// Each evaluation is a sweep of band x repeats jobs, held in memory while it runs, and
// the budget is max_evaluations of them: both are bounded before anything is queued.
void refuse_over_budget(const sweeper::Optimisation& optimisation, int most_jobs) {
  const long long band = optimisation.objective.band ? optimisation.objective.band->num : 1;
  const long long per_evaluation = band * optimisation.repeats;
  if (per_evaluation > most_jobs) {
    refuse_description(Error(ErrorKind::too_many_jobs, "/repeats",
                             "each evaluation is " + std::to_string(band) + " frequencies x " +
                                 std::to_string(optimisation.repeats) +
                                 " repeats = " + std::to_string(per_evaluation) +
                                 " jobs, more than this server queues for one request, " +
                                 std::to_string(most_jobs),
                             "fewer repeats or band frequencies: band num x repeats up to " +
                                 std::to_string(most_jobs)),
                       "optimisation");
  }
  const long long total = per_evaluation * optimisation.max_evaluations;
  const long long most_total = 100LL * most_jobs;
  if (total > most_total) {
    refuse_description(
        Error(ErrorKind::too_many_jobs, "/max_evaluations",
              std::to_string(optimisation.max_evaluations) + " evaluations of " +
                  std::to_string(per_evaluation) + " jobs are " + std::to_string(total) +
                  " jobs, more than this server runs for one optimisation, " +
                  std::to_string(most_total),
              "a smaller max_evaluations: max_evaluations x jobs per evaluation up to " +
                  std::to_string(most_total)),
        "optimisation");
  }
}

void post_optimisation(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  const bool estimate_only = dry_run(req);
  json doc = parse_body(req);
  check_inline_scene(doc, "optimisation");
  sweeper::Optimisation optimisation;
  try {
    optimisation = sweeper::parse_optimisation(sweeper::description_of(std::move(doc)),
                                               std::filesystem::path());
    const json scene = json::parse(optimisation.base_scene_json);
    refuse_packing_file(scene.value("/granules/packing_file"_json_pointer, std::string()));
  } catch (const Error& e) {
    refuse_description(e, "optimisation");
  }
  refuse_over_budget(optimisation, ctx.settings.max_jobs_per_request);
  if (estimate_only) {  // the plan per rung on this server's workers; nothing is stored
    send_json(res, 200,
              sweeper::estimate_json(
                  sweeper::estimate_optimisation(optimisation, false, ctx.settings.workers)));
    return;
  }
  StorePool::Lease store = ctx.stores.get();
  const double asked_unix_s = now_unix_s();
  const std::int64_t id = sweeper::queue_optimisation(*store, optimisation);
  const bool created = optimisation_or_404(*store, id).created_unix_s >= asked_unix_s - 1e-3;
  res.set_header("Location", "/v1/optimisations/" + std::to_string(id));
  send_json(res, created ? 201 : 200, optimisation_document(*store, id, true));
}

void list_optimisations(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  const Page page = page_of(req);
  StorePool::Lease store = ctx.stores.get();
  const std::vector<results::OptimisationRecord> records =
      store->optimisations().optimisations_after(page.after_id, page.size);
  json items = json::array();
  for (const results::OptimisationRecord& r : records) {
    items.push_back(optimisation_document(*store, r.optimisation_id, false));
  }
  send_json(res, 200,
            {{"optimisations", items},
             {"next_page_token",
              next_page_token(records.empty() ? 0 : records.back().optimisation_id,
                              records.size(), page)}});
}

void get_optimisation(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  StorePool::Lease store = ctx.stores.get();
  const std::int64_t id = optimisation_or_404(*store, path_id(req, 1, "optimisation")).optimisation_id;
  send_json(res, 200, optimisation_document(*store, id, true));
}

void cancel_optimisation(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  StorePool::Lease store = ctx.stores.get();
  const results::OptimisationRecord record =
      optimisation_or_404(*store, path_id(req, 1, "optimisation"));
  if (record.status == results::JobStatus::succeeded ||
      record.status == results::JobStatus::failed) {
    throw Problem(409, "optimisation-finished", "The optimisation has finished",
                  "optimisation " + std::to_string(record.optimisation_id) + " has " +
                      results::to_string(record.status) + ": there is nothing left to cancel");
  }
  if (!record.cancelled) store->optimisations().cancel_optimisation(record.optimisation_id);
  send_json(res, 200, optimisation_document(*store, record.optimisation_id, false));
}

}  // namespace

std::vector<RouteHandler> optimisation_routes() {
  return {
      {"POST", "/v1/optimisations", post_optimisation, {"dry_run"}},
      {"GET", "/v1/optimisations", list_optimisations, {"page_size", "page_token"}},
      {"GET", "/v1/optimisations/{id}", get_optimisation},
      {"POST", "/v1/optimisations/{id}/cancel", cancel_optimisation},
  };
}

}  // namespace granudamp::server
