// The endpoints of /v1 (docs/api.md, schemas/openapi.json). Each handler reads the request,
// asks the sweeper or the store, and answers JSON or a problem; none runs a simulation.
#include <algorithm>
#include <charconv>
#include <chrono>
#include <filesystem>
#include <sstream>
#include <variant>

#include "engine/error.hpp"
#include "engine/io/files.hpp"
#include "engine/io/result_json.hpp"
#include "engine/scene.hpp"
#include "jsonschema/validator.hpp"
#include "results/digest.hpp"
#include "server/http_support.hpp"
#include "server/route_tables.hpp"
#include "sweeper/sweeps/band_peaks.hpp"
#include "sweeper/planning/plan_estimate.hpp"
#include "sweeper/sweeps/result_tables.hpp"
#include "sweeper/scheduling/scheduler.hpp"
#include "sweeper/design_curves/fast_path.hpp"
#include "sweeper/sweeps/sweep.hpp"

namespace granudamp::server {
namespace {

using results::JobRecord;
using results::JobStatus;
using results::Store;

// A time column: null where the event has not happened (the store keeps 0).
json time_or_null(double unix_s) {
  return unix_s > 0 ? json(unix_s) : json(nullptr);
}

json counts_json(const results::SweepCounts& c) {
  return {{"queued", c.queued},       {"running", c.running},     {"succeeded", c.succeeded},
          {"failed", c.failed},       {"cancelled", c.cancelled}, {"total", c.total()}};
}

// queued (nothing started), running, succeeded (all done, none failed), failed (all done,
// some failed) or cancelled.
std::string sweep_status(const results::SweepRecord& sweep, const results::SweepCounts& c) {
  if (sweep.cancelled) return "cancelled";
  if (c.queued + c.running == 0) return c.failed > 0 ? "failed" : "succeeded";
  if (c.running > 0 || c.succeeded + c.failed + c.cancelled > 0) return "running";
  return "queued";
}

json sweep_json(Store& store, const results::SweepRecord& sweep, bool with_description) {
  const results::SweepState state = store.queue().sweep_state(sweep.sweep_id);
  const results::SweepCounts& c = state.counts;
  const int done = c.succeeded + c.failed + c.cancelled;
  const int left = c.queued + c.running;
  const double progress = c.total() == 0 ? 1.0 : (done + state.running_progress) / c.total();
  // Time left at the rate this sweep's jobs have run so far, over the whole pool, each
  // job weighed by its predicted CPU time.
  json eta_s = nullptr;
  if (left == 0) {
    eta_s = 0.0;
  } else if (state.first_started_unix_s > 0 && !sweep.cancelled) {
    const double t = sweeper::time_left_s(now_unix_s() - state.first_started_unix_s,
                                          state.done_cpu_s(), state.left_cpu_s);
    if (t >= 0) eta_s = t;
  }
  const std::string id = std::to_string(sweep.sweep_id);
  json body = {{"id", sweep.sweep_id},
               {"name", sweep.name},
               {"status", sweep_status(sweep, c)},
               {"created_unix_s", sweep.created_unix_s},
               {"counts", counts_json(c)},
               {"progress", progress},
               {"eta_s", eta_s},
               {"links",
                {{"self", "/v1/sweeps/" + id},
                 {"jobs", "/v1/jobs?sweep=" + id},
                 {"results", "/v1/results?sweep=" + id}}}};
  if (with_description) body["description"] = json::parse(sweep.description_json);
  return body;
}

json job_summary_json(const JobRecord& job) {
  const std::string id = std::to_string(job.job_id);
  json body = {{"id", job.job_id},
               {"sweep_id", job.sweep_id},
               {"index", job.index},
               {"repeat", job.repeat},
               {"status", results::to_string(job.status)},
               {"progress", job.status == JobStatus::succeeded ? 1.0 : job.progress},
               {"attempts", job.attempts},
               {"reused", job.reused},
               {"reused_from", job.reused ? json(job.reused_from) : json(nullptr)},
               {"error", job.error.empty() ? json(nullptr) : json(job.error)},
               {"queued_unix_s", time_or_null(job.queued_unix_s)},
               {"started_unix_s", time_or_null(job.started_unix_s)},
               {"finished_unix_s", time_or_null(job.finished_unix_s)},
               {"links", {{"self", "/v1/jobs/" + id}, {"series", "/v1/jobs/" + id + "/series"}}}};
  return body;
}

json job_json(Store& store, const JobRecord& job) {
  json body = job_summary_json(job);
  body["identity"] = job.identity;
  body["scene"] = json::parse(job.scene_json);
  const std::optional<std::string> result = store.results().result_json(job.job_id);
  body["result"] = result ? json::parse(*result) : json(nullptr);
  body["wall_time_s"] = result ? body["result"].value("wall_time_s", json(nullptr)) : json(nullptr);
  body["running_time_s"] = job.started_unix_s > 0 && job.finished_unix_s > job.started_unix_s
                               ? json(job.finished_unix_s - job.started_unix_s)
                               : json(nullptr);
  // The latest checkpoint of an unfinished job: a job claimed again resumes from it, so
  // it says how much work a stop would cost (docs/reliability.md "Checkpoints").
  const std::optional<results::StoredCheckpoint> checkpoint =
      store.checkpoints().describe(job.job_id);
  body["checkpoint"] = checkpoint ? json{{"written_unix_s", checkpoint->written_unix_s},
                                         {"phase", checkpoint->phase},
                                         {"step", checkpoint->step},
                                         {"worker", checkpoint->worker}}
                                  : json(nullptr);
  return body;
}

JobRecord job_or_404(Store& store, std::int64_t id) {
  std::optional<JobRecord> job = store.queue().job(id);
  if (!job) throw Problem(404, "not-found", "No such job", "there is no job " + std::to_string(id));
  return *job;
}

}  // namespace

[[noreturn]] void refuse_description(const Error& e, const std::string& what) {
  const std::vector<FieldError> errors = field_errors(e);
  switch (e.kind()) {
    case ErrorKind::invalid_document:
      throw Problem(400, "invalid-document", "Invalid " + what, e.what(), errors);
    case ErrorKind::too_many_jobs:
      throw Problem(413, "too-many-jobs", "Too many jobs", e.what(), errors);
    case ErrorKind::refused:
    case ErrorKind::unknown_path:
      break;
    case ErrorKind::failed:  // the server's fault: a 500, its cause in the log only
      throw std::runtime_error(e.what());
  }
  throw Problem(422, "cannot-run", "The " + what + " cannot run", e.what(), errors);
}

void check_inline_scene(const json& doc, const std::string& what, const std::string& scene_at) {
  if (!doc.is_object() || !doc.contains("scene")) return;  // the schema check says so
  if (doc["scene"].is_string()) {
    throw Problem(422, "cannot-run", "The " + what + " cannot run",
                  "/scene: over HTTP the scene must be an inline object (the server does not "
                  "read files a client names); put the scene file's contents in its place",
                  {{"/scene", "", "a file name (accepted: the scene as an inline object)",
                    "the scene as an inline object"}});
  }
  validate_against("scene", doc["scene"], scene_at, what);
}

void refuse_packing_file(const std::string& packing_file) {
  if (packing_file.empty()) return;
  throw Error(ErrorKind::refused, "/scene/granules/packing_file",
              "over HTTP the granules cannot come from a packing file (the server does not "
              "read files a client names)",
              "count, mass_kg or fill_ratio");
}

void validate_against(const std::string& name, const json& doc, const std::string& at,
                      const std::string& what) {
  const std::vector<jsonschema::Violation> violations = io::schema_validator(name).validate(doc);
  if (violations.empty()) return;
  std::vector<FieldError> errors;
  std::string detail;
  for (const jsonschema::Violation& v : violations) {
    errors.push_back({at + v.pointer, "", v.message, v.accepted});
    if (errors.size() > kMaxListedErrors) continue;  // Problem says how many are left out
    detail += (detail.empty() ? "" : "; ") + echoed(at + v.pointer, kMaxEchoedPointerChars) + ": " +
              v.message + (v.accepted.empty() ? "" : " (accepted: " + v.accepted + ")");
  }
  throw Problem(400, "invalid-document", "Invalid " + what,
                "the " + what + " does not follow schemas/" + name + ".schema.json: " + detail,
                errors);
}

namespace {

// A sweep description from a client, checked and expanded; nothing is queued.
struct CheckedSweep {
  sweeper::Sweep sweep;
  std::vector<sweeper::Job> jobs;
};

// `doc` parsed once by parse_body; its scene checked against the scene schema here and the
// whole against the sweep schema by parse_sweep, once each. `scene_at`: where the scene
// sits in the client's body ("/scene"; "" for POST /v1/runs, whose body is the scene).
CheckedSweep check_sweep(json doc, const std::string& what, int most_jobs,
                         const std::string& scene_at = "/scene") {
  check_inline_scene(doc, what, scene_at);
  CheckedSweep checked;
  std::vector<sweeper::Job>& jobs = checked.jobs;
  try {
    checked.sweep = sweeper::parse_sweep(sweeper::description_of(std::move(doc)),
                                         std::filesystem::path(), most_jobs);
    jobs = sweeper::expand(checked.sweep);
    for (const sweeper::Job& job : jobs) {
      if (const auto* damper = std::get_if<DamperScene>(&job.scene)) {
        refuse_packing_file(damper->granules.packing_file);
      }
    }
    sweeper::check_runnable(checked.sweep, jobs);
  } catch (const Error& e) {
    refuse_description(e, what);
  }
  return checked;
}

// Queues a checked sweep, or finds it queued already (the same name and description):
// its id and whether it is new. A sweep with a design map has its jobs answered from the
// store's map first (422 at /design_map or the axis the map refuses).
std::pair<std::int64_t, bool> queue(Store& store, CheckedSweep& checked) {
  const bool existed =
      store.queue().find_sweep(checked.sweep.name, checked.sweep.description_json).has_value();
  if (!existed) {
    try {
      sweeper::answer_design_curve_jobs(store, checked.sweep, checked.jobs);
    } catch (const Error& e) {
      refuse_description(e, "sweep");
    }
  }
  std::vector<results::NewJob> records;
  records.reserve(checked.jobs.size());
  for (sweeper::Job& job : checked.jobs) records.push_back(std::move(job.record));
  const std::int64_t id =
      store.queue().create_sweep(checked.sweep.name, checked.sweep.description_json, records);
  return {id, !existed};
}

void post_sweep(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  const bool estimate_only = dry_run(req);
  CheckedSweep checked =
      check_sweep(parse_body(req), "sweep", ctx.settings.max_jobs_per_request);
  if (estimate_only) {  // the estimate only, with the store's maps that would answer it
    sweeper::Estimate estimate = sweeper::estimate_sweep(checked.sweep);
    StorePool::Lease store = ctx.stores.get();
    sweeper::add_design_map_offers(estimate, *store, checked.sweep);
    send_json(res, 200, sweeper::estimate_json(estimate));
    return;
  }
  StorePool::Lease store = ctx.stores.get();
  const auto [id, created] = queue(*store, checked);
  res.set_header("Location", "/v1/sweeps/" + std::to_string(id));
  send_json(res, created ? 201 : 200, sweep_json(*store, sweep_or_404(*store, id), true));
}

void list_sweeps(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  const Page page = page_of(req);
  StorePool::Lease store = ctx.stores.get();
  const std::vector<results::SweepRecord> sweeps =
      store->queue().sweeps_after(page.after_id, page.size);
  json items = json::array();
  for (const results::SweepRecord& sweep : sweeps) items.push_back(sweep_json(*store, sweep, false));
  send_json(res, 200,
            {{"sweeps", items},
             {"next_page_token",
              next_page_token(sweeps.empty() ? 0 : sweeps.back().sweep_id, sweeps.size(), page)}});
}

void get_sweep(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  StorePool::Lease store = ctx.stores.get();
  send_json(res, 200, sweep_json(*store, sweep_or_404(*store, path_id(req, 1, "sweep")), true));
}

void cancel_sweep(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  StorePool::Lease store = ctx.stores.get();
  const results::SweepRecord sweep = sweep_or_404(*store, path_id(req, 1, "sweep"));
  const results::SweepCounts c = store->queue().counts(sweep.sweep_id);
  if (!sweep.cancelled && c.queued + c.running == 0) {
    throw Problem(409, "sweep-finished", "The sweep has finished",
                  "sweep " + std::to_string(sweep.sweep_id) + " has finished (" +
                      std::to_string(c.succeeded) + " succeeded, " + std::to_string(c.failed) +
                      " failed): there is nothing left to cancel");
  }
  if (!sweep.cancelled) store->queue().cancel_sweep(sweep.sweep_id);
  send_json(res, 200, sweep_json(*store, sweep_or_404(*store, sweep.sweep_id), false));
}

void post_run(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  json scene = parse_body(req);
  if (!scene.is_object()) {
    throw Problem(400, "invalid-document", "Invalid scene",
                  "the body must be a scene object (schemas/scene.schema.json)",
                  {{"", "", "not an object (accepted: a JSON object)", "a JSON object"}});
  }
  // A sweep of one point, named by the scene (its canonical text, keys sorted): the same
  // scene posted again is the same run. Made from the parsed document, not parsed again.
  const std::string name = "run-" + results::sha256_hex(scene.dump()).substr(0, 16);
  json description = {{"name", name}, {"scene", std::move(scene)}};
  CheckedSweep checked;
  try {
    checked = check_sweep(std::move(description), "scene", ctx.settings.max_jobs_per_request, "");
  } catch (Problem& p) {
    for (FieldError& e : p.errors) {
      if (e.pointer.rfind("/scene", 0) == 0) e.pointer.erase(0, 6);  // into the body
    }
    throw;
  }
  StorePool::Lease store = ctx.stores.get();
  const auto [sweep_id, created] = queue(*store, checked);
  const std::vector<JobRecord> jobs = store->queue().jobs_after({sweep_id, std::nullopt}, 0, 1);
  if (jobs.empty()) throw std::runtime_error("a run was queued without its job");
  res.set_header("Location", "/v1/jobs/" + std::to_string(jobs.front().job_id));
  send_json(res, created ? 201 : 200, job_json(*store, jobs.front()));
}

void list_jobs(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  const Page page = page_of(req);
  results::JobFilter filter;
  StorePool::Lease store = ctx.stores.get();
  if (const std::optional<std::int64_t> sweep = query_id(req, "sweep")) {
    filter.sweep_id = sweep_or_404(*store, *sweep).sweep_id;
  }
  if (req.has_param("status")) {
    const std::string text = req.get_param_value("status");
    filter.status = results::parse_job_status(text);
    if (!filter.status) {
      throw invalid_parameter("status", "status=" + text + " is not a job status",
                              "queued, running, succeeded, failed, cancelled");
    }
  }
  const std::vector<JobRecord> jobs = store->queue().jobs_after(filter, page.after_id, page.size);
  json items = json::array();
  for (const JobRecord& job : jobs) items.push_back(job_summary_json(job));
  send_json(res, 200,
            {{"jobs", items},
             {"next_page_token",
              next_page_token(jobs.empty() ? 0 : jobs.back().job_id, jobs.size(), page)}});
}

void get_job(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  StorePool::Lease store = ctx.stores.get();
  send_json(res, 200, job_json(*store, job_or_404(*store, path_id(req, 1, "job"))));
}

void get_series(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  StorePool::Lease store = ctx.stores.get();
  const JobRecord job = job_or_404(*store, path_id(req, 1, "job"));
  const std::string accept = req.get_header_value("Accept");
  const bool csv = accept.find("text/csv") != std::string::npos;
  const bool json_ok = accept.empty() || accept.find("application/json") != std::string::npos ||
                       accept.find("*/*") != std::string::npos ||
                       accept.find("application/*") != std::string::npos;
  if (!csv && !json_ok) {
    throw Problem(406, "not-acceptable", "Not acceptable",
                  "the series is served as text/csv or application/json, not " + accept);
  }
  const std::vector<double> flat = store->results().series(job.job_id);
  if (flat.empty()) {
    throw Problem(404, "no-series", "No series",
                  "job " + std::to_string(job.job_id) + " has no time series (it is " +
                      results::to_string(job.status) +
                      "; a series exists once a job with granules has succeeded)");
  }
  std::vector<SeriesSample> samples(flat.size() / 6);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double* row = &flat[6 * i];
    samples[i] = {row[0], row[1], row[2], row[3], row[4], row[5]};
  }
  if (csv) {
    std::ostringstream out;
    io::write_series_csv(out, samples);
    res.status = 200;
    res.set_content(out.str(), "text/csv");
    return;
  }
  json columns = json::object();
  const char* names[] = {"t_s", "z1_m", "z2_m", "floor_force_N", "ceiling_force_N", "wall_force_N"};
  for (int c = 0; c < 6; ++c) {
    json values = json::array();
    for (std::size_t i = 0; i < samples.size(); ++i) values.push_back(flat[6 * i + c]);
    columns[names[c]] = std::move(values);
  }
  send_json(res, 200, {{"job_id", job.job_id}, {"samples", samples.size()}, {"series", columns}});
}

std::optional<double> number_in(const std::string& text) {
  double value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

// A filter on one column: "=1.45" (equal, as numbers when both are), "=0.5..1.5" (from,
// to, inclusive; either end may be left out), or text. The cell is as the store typed it:
// a number is compared as a number, text as text.
bool passes(const sweeper::Cell& cell, const std::string& wanted) {
  if (std::holds_alternative<std::monostate>(cell)) return false;
  const std::size_t dots = wanted.find("..");
  const std::optional<double> value = sweeper::number_of(cell);
  if (dots != std::string::npos) {
    if (!value) return false;
    const std::optional<double> low = number_in(wanted.substr(0, dots));
    const std::optional<double> high = number_in(wanted.substr(dots + 2));
    return (!low || *value >= *low) && (!high || *value <= *high);
  }
  if (value) {
    const std::optional<double> target = number_in(wanted);
    return target && *value == *target;
  }
  return std::get<std::string>(cell) == wanted;
}

void get_results(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  StorePool::Lease store = ctx.stores.get();
  std::int64_t sweep_id = 0;
  if (const std::optional<std::int64_t> sweep = query_id(req, "sweep")) {
    sweep_id = sweep_or_404(*store, *sweep).sweep_id;
  }
  const std::string format = req.has_param("format") ? req.get_param_value("format") : "json";
  if (format != "json" && format != "csv") {
    throw invalid_parameter("format", "format=" + format + " is not served", "json, csv");
  }
  sweeper::Table table = store->results().results_table(sweep_id);
  for (const auto& [name, wanted] : req.params) {
    if (name == "sweep" || name == "format") continue;
    const auto column = std::find(table.columns.begin(), table.columns.end(), name);
    if (column == table.columns.end()) {
      std::string accepted;
      for (const std::string& c : table.columns) accepted += (accepted.empty() ? "" : ", ") + c;
      throw invalid_parameter(name, echoed(name) + " is not a column of these results",
                              "sweep, format, or a column: " + accepted);
    }
    const std::size_t at = static_cast<std::size_t>(column - table.columns.begin());
    // Not the binding itself: clang 14 (the fuzz build) cannot capture a structured binding.
    std::erase_if(table.rows,
                  [&at, &value = wanted](const auto& row) { return !passes(row[at], value); });
  }
  if (format == "csv") {
    res.status = 200;
    res.set_content(sweeper::to_csv(table), "text/csv");
    return;
  }
  json answer = {{"columns", table.columns}, {"rows", sweeper::to_json(table)}};
  // One sweep over frequency also gets its band's peaks (of all its jobs: the column
  // filters select rows, not the band).
  if (sweep_id != 0) {
    answer["band_peaks"] = sweeper::band_peaks_json(sweeper::band_peaks(*store, sweep_id));
  }
  send_json(res, 200, answer);
}

// The database file and its write-ahead log, in bytes (0 for one not there).
std::uintmax_t store_bytes(const std::string& db) {
  std::uintmax_t bytes = 0;
  for (const std::string& file : {db, db + "-wal"}) {
    std::error_code error;
    const std::uintmax_t size = std::filesystem::file_size(file, error);
    if (!error) bytes += size;
  }
  return bytes;
}

void get_health(const httplib::Request&, httplib::Response& res, Context& ctx) {
  StorePool::Lease store = ctx.stores.get();
  const results::SweepCounts jobs = store->queue().counts(0);
  send_json(res, 200,
            {{"status", "ok"},
             {"engine_version", kEngineVersion},
             {"schema_version", Store::schema_version()},
             {"workers", ctx.settings.workers},
             {"jobs_running", jobs.running},
             {"jobs_queued", jobs.queued},
             {"store_bytes", store_bytes(ctx.stores.path())}});
}

// The JSON Schemas in schemas/ by name ("scene" or "scene.schema.json").
std::filesystem::path schema_file(const std::string& name) {
  const std::string suffix = ".schema.json";
  const std::string base = name.size() > suffix.size() &&
                                   name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0
                               ? name.substr(0, name.size() - suffix.size())
                               : name;
  return std::filesystem::path(io::schema_dir()) / (base + suffix);
}

std::vector<std::string> schema_names() {
  std::vector<std::string> names;
  const std::string suffix = ".schema.json";
  for (const auto& entry : std::filesystem::directory_iterator(io::schema_dir())) {
    const std::string file = entry.path().filename().string();
    if (file.size() > suffix.size() &&
        file.compare(file.size() - suffix.size(), suffix.size(), suffix) == 0) {
      names.push_back(file.substr(0, file.size() - suffix.size()));
    }
  }
  std::sort(names.begin(), names.end());
  return names;
}

void list_schemas(const httplib::Request&, httplib::Response& res, Context&) {
  json items = json::array();
  for (const std::string& name : schema_names()) {
    items.push_back({{"name", name}, {"link", "/v1/schemas/" + name}});
  }
  send_json(res, 200, {{"schemas", items}});
}

void get_schema(const httplib::Request& req, httplib::Response& res, Context&) {
  const std::string name = req.matches[1].str();
  const std::vector<std::string> names = schema_names();
  const std::filesystem::path file = schema_file(name);
  if (std::find(names.begin(), names.end(), file.stem().stem().string()) == names.end()) {
    std::string accepted;
    for (const std::string& n : names) accepted += (accepted.empty() ? "" : ", ") + n;
    throw Problem(404, "not-found", "No such schema",
                  "there is no schema '" + echoed(name) + "' (accepted: " + accepted + ")");
  }
  res.status = 200;
  res.set_content(io::read_text(file, "schema"), "application/schema+json");
}

void get_openapi(const httplib::Request&, httplib::Response& res, Context&) {
  const std::filesystem::path file = std::filesystem::path(io::schema_dir()) / "openapi.json";
  res.status = 200;
  res.set_content(io::read_text(file, "OpenAPI description"), "application/json");
}

}  // namespace

results::SweepRecord sweep_or_404(Store& store, std::int64_t id) {
  std::optional<results::SweepRecord> sweep = store.queue().sweep(id);
  if (!sweep) {
    throw Problem(404, "not-found", "No such sweep", "there is no sweep " + std::to_string(id));
  }
  return *sweep;
}

std::vector<RouteHandler> sweep_routes() {
  return {
      {"POST", "/v1/sweeps", post_sweep, {"dry_run"}},
      {"GET", "/v1/sweeps", list_sweeps, {"page_size", "page_token"}},
      {"GET", "/v1/sweeps/{id}", get_sweep},
      {"GET", "/v1/sweeps/{id}/columns", get_sweep_columns, {"scalars"}},
      {"POST", "/v1/sweeps/{id}/cancel", cancel_sweep},
      {"POST", "/v1/runs", post_run},
      {"GET", "/v1/jobs", list_jobs, {"sweep", "status", "page_size", "page_token"}},
      {"GET", "/v1/jobs/{id}", get_job},
      {"GET", "/v1/jobs/{id}/series", get_series},
      {"GET", "/v1/results", get_results, {}, true},
      {"GET", "/v1/health", get_health},
      {"GET", "/v1/schemas", list_schemas},
      {"GET", "/v1/schemas/{name}", get_schema},
      {"GET", "/v1/openapi.json", get_openapi},
  };
}

const std::vector<RouteHandler>& route_handlers() {
  static const std::vector<RouteHandler> table = [] {
    std::vector<RouteHandler> all = sweep_routes();
    for (RouteHandler& route : optimisation_routes()) all.push_back(std::move(route));
    for (RouteHandler& route : map_routes()) all.push_back(std::move(route));
    return all;
  }();
  return table;
}

}  // namespace granudamp::server
