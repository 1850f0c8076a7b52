#include "results/store.hpp"

#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <string_view>
#include <thread>
#include <unordered_map>

#include "results/digest.hpp"
#include "results/fields.hpp"
#include "results/schema.hpp"
#include "results/series_codec.hpp"
#include "results/store_internal.hpp"

namespace granudamp::results {

using namespace internal;

namespace {

// SQLite's busy handler: try again after a millisecond, for up to kBusyTimeout_ms.
// sqlite3_busy_timeout's own waits grow to 100 ms, which makes a writer that just missed
// the lock wait long after it is free.
int retry_soon(void*, int tries_so_far) {
  if (tries_so_far >= kBusyTimeout_ms) return 0;
  std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return 1;
}

}  // namespace

const char* to_string(JobStatus status) {
  return kStatusNames[static_cast<int>(status)];
}

Store::Impl::Impl(const std::string& file, Store::Access access) : path(file) {
  const bool read_only = access == Store::Access::read_only;
  // A WAL store is read through its -shm file, which SQLite must create when it is
  // missing. Where it cannot (a read-only disk or directory) and none exists, no process
  // can be writing the store, so it is opened immutable: read as the file stands.
  const std::string shm = file + "-shm";
  const std::string directory = std::filesystem::path(file).parent_path().empty()
                                    ? std::string(".")
                                    : std::filesystem::path(file).parent_path().string();
  const bool immutable = read_only && ::access(shm.c_str(), F_OK) != 0 &&
                         ::access(directory.c_str(), W_OK) != 0;
  std::string uri = "file:";
  for (const char c : file) {
    if (c == '%' || c == '?' || c == '#') {
      char escaped[4];
      std::snprintf(escaped, sizeof escaped, "%%%02X", static_cast<unsigned char>(c));
      uri += escaped;
    } else {
      uri += c;
    }
  }
  uri += "?immutable=1";
  const int rc = sqlite3_open_v2(
      immutable ? uri.c_str() : file.c_str(), &db,
      (read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE) |
          SQLITE_OPEN_EXRESCODE | (immutable ? SQLITE_OPEN_URI : 0),
      nullptr);
  if (rc != SQLITE_OK) {
    const std::string message = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
    sqlite3_close_v2(db);
    db = nullptr;
    throw StoreError(file + ": cannot open the results database: " + message);
  }
  try {
    sqlite3_busy_handler(db, retry_soon, nullptr);
    internal::register_checksum_function(db);
    internal::check_structure_once(db, path);
    // Read-only checks first, in one snapshot (another process may be migrating the file
    // this instant): a file this code must refuse is left exactly as it was
    // (journal_mode=WAL below would rewrite its header).
    {
      Transaction snapshot(db, path, Transaction::read);
      const std::int64_t version = pragma_integer("user_version");
      const int current = Store::schema_version();
      if (version > current) {
        throw StoreError(file + ": schema version " + std::to_string(version) +
                         " is newer than this granudamp understands (" + std::to_string(current) +
                         "); it was written by a newer granudamp: use that, or another --db "
                         "file. The file was not changed");
      }
      if (version == 0 && Statement(db, "SELECT 1 FROM sqlite_schema LIMIT 1", path).step()) {
        throw StoreError(file +
                         ": an SQLite database that is not a granudamp store (it has tables but "
                         "no schema version); choose another --db file. The file was not changed");
      }
      if (read_only && version < current) {
        throw StoreError(file + ": schema version " + std::to_string(version) +
                         " is older than this granudamp's (" + std::to_string(current) +
                         ") and a read-only open cannot migrate it; open it once where it can "
                         "be written (granudamp sweep or serve). The file was not changed");
      }
      snapshot.commit();
    }
    if (read_only) return;  // a WAL store is read as it is, without its -shm if need be
    enter_wal_mode();
    // FULL: a commit is on disk before the call returns, so a finished result survives a
    // power cut as well as a kill -9. One fsync per call, small beside a job's run time.
    exec("PRAGMA synchronous = FULL", "setting synchronous");
    migrate();
    remake_results_view_if_stale();
    exec("PRAGMA foreign_keys = ON", "enabling foreign keys");
    if (pragma_integer("foreign_keys") != 1) {
      throw StoreError(file + ": this SQLite cannot enforce foreign keys");
    }
  } catch (...) {
    sqlite3_close_v2(db);
    db = nullptr;
    throw;
  }
}

// Switching a file to WAL takes an exclusive lock, and SQLite answers "database is locked"
// at once rather than waiting on busy_timeout when another connection holds the file (two
// processes opening a new store together), so the wait is here.
void Store::Impl::enter_wal_mode() {
  const auto give_up =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(kBusyTimeout_ms);
  for (;;) {
    sqlite3_stmt* statement = nullptr;
    int rc = sqlite3_prepare_v2(db, "PRAGMA journal_mode = WAL", -1, &statement, nullptr);
    std::string mode;
    if (rc == SQLITE_OK) {
      rc = sqlite3_step(statement);
      if (rc == SQLITE_ROW) {
        mode = reinterpret_cast<const char*>(sqlite3_column_text(statement, 0));
        rc = SQLITE_OK;
      }
    }
    sqlite3_finalize(statement);
    if (rc == SQLITE_OK && mode == "wal") return;
    if (rc == SQLITE_OK) {
      throw StoreError(path + ": cannot switch to WAL mode (the journal mode stays \"" + mode +
                       "\"); the store needs a file on a local disk");
    }
    if ((rc & 0xff) != SQLITE_BUSY || std::chrono::steady_clock::now() > give_up) {
      throw StoreError(path + ": switching to WAL mode: " + sqlite3_errmsg(db));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// results_view holds no data and is made from the field list (results/fields.hpp): a file
// whose view was made from another list (an older build) gets this build's. Under the
// write lock, so that two processes opening the file at once remake it once.
void Store::Impl::remake_results_view_if_stale() {
  const std::string wanted = fields::results_view_sql();
  const auto stored = [&] {
    Statement view(
        db, "SELECT sql FROM sqlite_master WHERE type = 'view' AND name = 'results_view'", path);
    return view.step() ? view.text(0) + ";\n" : std::string();
  };
  if (stored() == wanted) return;
  Transaction transaction(db, path, Transaction::write);
  if (stored() == wanted) return;
  exec(schema::results_view_from_field_list(), "remaking results_view from the field list");
  transaction.commit();
}

// Each missing step in its own transaction, re-reading the version under the write lock
// so that two processes opening an old file at once apply every step exactly once. Steps
// run with foreign_keys off (it cannot change inside a transaction, and SQLite's recipe
// for rebuilding a table needs it off) and are checked with foreign_key_check before
// they commit.
void Store::Impl::migrate() {
  for (const schema::Migration& step : schema::migrations()) {
    if (pragma_integer("user_version") >= step.version) continue;
    Transaction transaction(db, path, Transaction::write);
    const std::int64_t version = pragma_integer("user_version");
    if (version >= step.version) continue;
    if (version != step.version - 1) {
      throw StoreError(path + ": schema version " + std::to_string(version) +
                       " cannot be migrated by step " + std::to_string(step.version));
    }
    const std::string doing = "migrating to schema version " + std::to_string(step.version) + " (" +
                              std::string(step.summary) + ")";
    exec(step.sql, doing);
    if (Statement(db, "PRAGMA foreign_key_check", path).step()) {
      throw StoreError(path + ": " + doing + " left rows that break a foreign key");
    }
    exec("PRAGMA user_version = " + std::to_string(step.version), doing);
    transaction.commit();
  }
}

// Inside a write transaction.
void Store::Impl::requeue_expired(double now) {
  Statement(db,
            "UPDATE jobs SET status = 'queued', worker = NULL, lease_expires_unix_s = NULL, "
            "progress = 0 WHERE status = 'running' AND lease_expires_unix_s < ?1",
            path)
      .bind(1, now)
      .run();
}

// The job whose result a job with this identity can reuse, 0 if none: the first that
// succeeded by running (never a reused one, so a chain is one link long).
std::int64_t Store::Impl::reuse_source(const std::string& identity) {
  Statement source(db,
                   "SELECT id FROM jobs WHERE identity = ?1 AND status = 'succeeded' AND "
                   "reused = 0 ORDER BY id LIMIT 1",
                   path);
  source.bind(1, identity);
  return source.step() ? source.integer(0) : 0;
}

Store::Store(const std::string& path, Access access) : impl_(new Impl(path, access)) {}
Store::~Store() {
  delete impl_;
}

int Store::schema_version() {
  return schema::migrations().back().version;
}

std::int64_t Store::create_sweep(const std::string& name, const std::string& description_json,
                                 const std::vector<NewJob>& jobs) {
  std::lock_guard lock(impl_->mutex);
  const std::string hash = sha256_hex(description_json);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement existing(impl_->db, "SELECT id FROM sweeps WHERE name = ?1 AND description_hash = ?2",
                     impl_->path);
  existing.bind(1, name).bind(2, hash);
  if (existing.step()) return existing.integer(0);  // resume; nothing to commit

  const double now = now_unix_s();
  Statement sweep(impl_->db,
                  "INSERT INTO sweeps (name, description_json, description_hash, created_unix_s) "
                  "VALUES (?1, ?2, ?3, ?4)",
                  impl_->path);
  sweep.bind(1, name).bind(2, description_json).bind(3, hash).bind(4, now).run();
  const std::int64_t sweep_id = sqlite3_last_insert_rowid(impl_->db);

  Statement job(impl_->db,
                "INSERT INTO jobs (sweep_id, job_index, repeat, identity, scene_json, settle_key, "
                "status, progress, reused, reused_from, queued_unix_s, finished_unix_s) "
                "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)",
                impl_->path);
  Statement parameter(impl_->db,
                      "INSERT INTO job_parameters (job_id, path, position, value) "
                      "VALUES (?1, ?2, ?3, ?4)",
                      impl_->path);
  for (std::size_t index = 0; index < jobs.size(); ++index) {
    const NewJob& new_job = jobs[index];
    const std::int64_t source = impl_->reuse_source(new_job.identity);
    job.reset();
    job.bind(1, sweep_id)
        .bind(2, static_cast<std::int64_t>(index))
        .bind(3, new_job.repeat)
        .bind(4, new_job.identity)
        .bind(5, new_job.scene_json)
        .bind_text_or_null(6, new_job.settle_key)
        .bind(7, source ? "succeeded" : "queued")
        .bind(8, source ? 1.0 : 0.0)
        .bind(9, source ? 1 : 0)
        .bind(11, now);
    if (source) job.bind(10, source).bind(12, now);
    job.run();
    const std::int64_t job_id = sqlite3_last_insert_rowid(impl_->db);
    for (std::size_t position = 0; position < new_job.parameters.size(); ++position) {
      const auto& [path, value] = new_job.parameters[position];
      parameter.reset();
      parameter.bind(1, job_id)
          .bind(2, path)
          .bind(3, static_cast<std::int64_t>(position))
          .bind(4, value)
          .run();
    }
  }
  transaction.commit();
  return sweep_id;
}

std::optional<JobRecord> Store::claim_job(const std::string& worker, double lease_s,
                                          std::int64_t sweep_id) {
  if (worker.empty() || !(lease_s > 0)) {
    throw StoreError(impl_->path + ": claim_job needs a worker name and a lease > 0 s (got \"" +
                     worker + "\", " + round_trip_text(lease_s) + " s)");
  }
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  const double now = now_unix_s();
  impl_->requeue_expired(now);
  Statement claim(impl_->db,
                  "UPDATE jobs SET status = 'running', worker = ?1, lease_expires_unix_s = ?2, "
                  "attempts = attempts + 1, progress = 0, error = NULL, started_unix_s = ?3, "
                  "finished_unix_s = NULL "
                  "WHERE id = (SELECT id FROM jobs WHERE status = 'queued' "
                  "AND (?4 = 0 OR sweep_id = ?4) ORDER BY sweep_id, job_index LIMIT 1) "
                  "RETURNING " +
                      std::string(kJobColumns),
                  impl_->path);
  claim.bind(1, worker).bind(2, now + lease_s).bind(3, now).bind(4, sweep_id);
  std::optional<JobRecord> job;
  if (claim.step()) job = job_record(claim, impl_->path);
  claim.run();
  transaction.commit();
  return job;
}

bool Store::renew_lease(std::int64_t job_id, const std::string& worker, double lease_s,
                        double progress) {
  if (!(lease_s > 0)) {
    throw StoreError(impl_->path + ": renew_lease needs a lease > 0 s, not " +
                     round_trip_text(lease_s));
  }
  std::lock_guard lock(impl_->mutex);
  Statement renew(impl_->db,
                  "UPDATE jobs SET lease_expires_unix_s = ?1, progress = COALESCE(?2, progress) "
                  "WHERE id = ?3 AND status = 'running' AND worker = ?4",
                  impl_->path);
  renew.bind(1, now_unix_s() + lease_s).bind(3, job_id).bind(4, worker);
  if (!std::isnan(progress)) renew.bind(2, std::clamp(progress, 0.0, 1.0));
  renew.run();
  return sqlite3_changes(impl_->db) == 1;
}

namespace internal {

void check_output(const std::string& path, std::int64_t job_id, const JobOutput& output) {
  for (const auto& [name, value] : output.scalars) {
    if (std::isnan(value)) {
      throw StoreError(path + ": job " + std::to_string(job_id) + "'s result scalar " + name +
                       " is NaN; a result holds numbers only");
    }
  }
}

void insert_output(sqlite3* db, const std::string& path, std::int64_t job_id,
                   const std::string& identity, const JobOutput& output,
                   const std::string& series_blob, double now) {
  Statement(db,
            "INSERT INTO results (job_id, result_json, wall_time_s, result_sha256) "
            "VALUES (?1, ?2, ?3, granudamp_sha256(?2))",
            path)
      .bind(1, job_id)
      .bind(2, output.result_json)
      .bind(3, output.wall_time_s)
      .run();
  Statement scalar(db, "INSERT INTO result_scalars (job_id, name, value) VALUES (?1, ?2, ?3)",
                   path);
  for (const auto& [name, value] : output.scalars) {
    scalar.reset();
    scalar.bind(1, job_id).bind(2, name).bind(3, value).run();
  }
  Statement(db,
            "INSERT INTO series (job_id, blob, blob_sha256) VALUES (?1, ?2, granudamp_sha256(?2))",
            path)
      .bind(1, job_id)
      .bind_blob(2, series_blob)
      .run();
  // Jobs queued with this identity (in this sweep or another) need not run any more.
  Statement(db,
            "UPDATE jobs SET status = 'succeeded', reused = 1, reused_from = ?1, progress = 1, "
            "finished_unix_s = ?2 WHERE identity = ?3 AND status = 'queued'",
            path)
      .bind(1, job_id)
      .bind(2, now)
      .bind(3, identity)
      .run();
}

}  // namespace internal

bool Store::finish_job(std::int64_t job_id, const std::string& worker, const JobOutput& output) {
  // Everything that can be refused is checked before the transaction starts.
  check_output(impl_->path, job_id, output);
  const std::string series_blob = encode_series(output.series, kSeriesColumns);

  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  const double now = now_unix_s();
  Statement finish(
      impl_->db,
      "UPDATE jobs SET status = 'succeeded', progress = 1, lease_expires_unix_s = NULL, "
      "finished_unix_s = ?1 WHERE id = ?2 AND status = 'running' AND worker = ?3 "
      "RETURNING identity",
      impl_->path);
  finish.bind(1, now).bind(2, job_id).bind(3, worker);
  if (!finish.step()) return false;  // rolled back: not this worker's any more
  const std::string identity = finish.text(0);
  finish.run();
  insert_output(impl_->db, impl_->path, job_id, identity, output, series_blob, now);
  transaction.commit();
  return true;
}

bool Store::fail_job(std::int64_t job_id, const std::string& worker, const std::string& error) {
  std::lock_guard lock(impl_->mutex);
  Statement fail(impl_->db,
                 "UPDATE jobs SET status = 'failed', error = ?1, lease_expires_unix_s = NULL, "
                 "finished_unix_s = ?2 WHERE id = ?3 AND status = 'running' AND worker = ?4",
                 impl_->path);
  fail.bind(1, error).bind(2, now_unix_s()).bind(3, job_id).bind(4, worker).run();
  return sqlite3_changes(impl_->db) == 1;
}

void Store::cancel_sweep(std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement(impl_->db, "UPDATE sweeps SET cancelled = 1 WHERE id = ?1", impl_->path)
      .bind(1, sweep_id)
      .run();
  if (sqlite3_changes(impl_->db) != 1) {
    throw StoreError(impl_->path + ": there is no sweep " + std::to_string(sweep_id) +
                     " to cancel");
  }
  Statement(impl_->db,
            "UPDATE jobs SET status = 'cancelled', lease_expires_unix_s = NULL, "
            "finished_unix_s = ?1 WHERE sweep_id = ?2 AND status IN ('queued', 'running')",
            impl_->path)
      .bind(1, now_unix_s())
      .bind(2, sweep_id)
      .run();
  transaction.commit();
}

bool Store::sweep_cancelled(std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Statement sweep(impl_->db, "SELECT cancelled FROM sweeps WHERE id = ?1", impl_->path);
  sweep.bind(1, sweep_id);
  if (!sweep.step()) {
    throw StoreError(impl_->path + ": there is no sweep " + std::to_string(sweep_id));
  }
  return sweep.integer(0) != 0;
}

bool Store::release_job(std::int64_t job_id, const std::string& worker) {
  std::lock_guard lock(impl_->mutex);
  Statement release(
      impl_->db,
      "UPDATE jobs SET status = 'queued', worker = NULL, lease_expires_unix_s = NULL, "
      "progress = 0 WHERE id = ?1 AND status = 'running' AND worker = ?2",
      impl_->path);
  release.bind(1, job_id).bind(2, worker).run();
  return sqlite3_changes(impl_->db) == 1;
}

SweepCounts Store::counts(std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Statement count(impl_->db,
                  "SELECT status, count(*) FROM jobs WHERE ?1 = 0 OR sweep_id = ?1 GROUP BY status",
                  impl_->path);
  count.bind(1, sweep_id);
  SweepCounts counts;
  while (count.step()) {
    const int n = static_cast<int>(count.integer(1));
    switch (status_from(count.text(0), impl_->path)) {
      case JobStatus::queued:
        counts.queued = n;
        break;
      case JobStatus::running:
        counts.running = n;
        break;
      case JobStatus::succeeded:
        counts.succeeded = n;
        break;
      case JobStatus::failed:
        counts.failed = n;
        break;
      case JobStatus::cancelled:
        counts.cancelled = n;
        break;
    }
  }
  return counts;
}

std::optional<JobRecord> Store::job(std::int64_t job_id) {
  std::lock_guard lock(impl_->mutex);
  Statement job(impl_->db, "SELECT " + std::string(kJobColumns) + " FROM jobs WHERE id = ?1",
                impl_->path);
  job.bind(1, job_id);
  if (!job.step()) return std::nullopt;
  return job_record(job, impl_->path);
}

std::vector<JobRecord> Store::jobs(std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Statement job(impl_->db,
                "SELECT " + std::string(kJobColumns) +
                    " FROM jobs WHERE ?1 = 0 OR sweep_id = ?1 ORDER BY sweep_id, job_index",
                impl_->path);
  job.bind(1, sweep_id);
  std::vector<JobRecord> jobs;
  while (job.step()) jobs.push_back(job_record(job, impl_->path));
  return jobs;
}

std::optional<std::string> Store::result_json(std::int64_t job_id) {
  std::lock_guard lock(impl_->mutex);
  Statement result(
      impl_->db,
      "SELECT r.result_json, r.result_sha256, r.job_id FROM jobs AS j JOIN results AS r "
      "ON r.job_id = COALESCE(j.reused_from, j.id) WHERE j.id = ?1",
      impl_->path);
  result.bind(1, job_id);
  if (!result.step()) return std::nullopt;
  std::string text = result.text(0);
  internal::check_checksum(impl_->path, result.integer(2), "result", text, result.text(1));
  return text;
}

std::vector<double> Store::series(std::int64_t job_id) {
  std::lock_guard lock(impl_->mutex);
  Statement series(impl_->db,
                   "SELECT s.blob, s.blob_sha256, s.job_id FROM jobs AS j JOIN series AS s "
                   "ON s.job_id = COALESCE(j.reused_from, j.id) WHERE j.id = ?1",
                   impl_->path);
  series.bind(1, job_id);
  if (!series.step()) return {};
  const std::string blob = series.blob(0);
  internal::check_checksum(impl_->path, series.integer(2), "series", blob, series.text(1));
  return decode_series(blob);
}

Store::Table Store::results_table(std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path,
                          Transaction::read);  // one snapshot for both queries
  Table table;
  std::unordered_map<std::int64_t, std::size_t> row_of_job;
  Statement view(impl_->db,
                 "SELECT * FROM results_view WHERE ?1 = 0 OR sweep_id = ?1 ORDER BY job_id",
                 impl_->path);
  view.bind(1, sweep_id);
  for (int column = 0; column < view.columns(); ++column)
    table.columns.push_back(view.name(column));
  while (view.step()) {
    row_of_job[view.integer(0)] = table.rows.size();
    auto& row = table.rows.emplace_back();
    for (int column = 0; column < view.columns(); ++column) row.push_back(view.display(column));
  }

  // Swept paths the view has no column for, in the order of the axes.
  Statement parameters(impl_->db,
                       "SELECT p.job_id, p.path, p.value FROM job_parameters AS p "
                       "JOIN jobs AS j ON j.id = p.job_id WHERE ?1 = 0 OR j.sweep_id = ?1 "
                       "ORDER BY j.sweep_id, p.position, p.job_id",
                       impl_->path);
  parameters.bind(1, sweep_id);
  std::unordered_map<std::string, std::size_t> column_of_path;
  const std::size_t view_columns = table.columns.size();
  while (parameters.step()) {
    const std::string path = parameters.text(1);
    auto found = column_of_path.find(path);
    if (found == column_of_path.end()) {
      std::string name = path;
      std::replace(name.begin(), name.end(), '.', '_');
      const auto begin = table.columns.begin(), end = table.columns.end();
      if (std::find(begin, begin + static_cast<std::ptrdiff_t>(view_columns), name) !=
          begin + static_cast<std::ptrdiff_t>(view_columns)) {
        continue;  // the view has it, from the scene
      }
      if (std::find(begin, end, name) != end) name = path;  // a.b_c and a_b.c: keep both
      found = column_of_path.emplace(path, table.columns.size()).first;
      table.columns.push_back(name);
      for (auto& row : table.rows) row.emplace_back();
    }
    table.rows[row_of_job.at(parameters.integer(0))][found->second] =
        round_trip_text(parameters.real(2));
  }

  // The stored errors of the failed jobs, as a last column only where there is one (the
  // view has none: it shows what the scene and the result say).
  Statement errors(impl_->db,
                   "SELECT id, error FROM jobs WHERE (?1 = 0 OR sweep_id = ?1) "
                   "AND status = 'failed' AND error IS NOT NULL ORDER BY id",
                   impl_->path);
  errors.bind(1, sweep_id);
  std::optional<std::size_t> error_column;
  while (errors.step()) {
    if (!error_column) {
      error_column = table.columns.size();
      table.columns.push_back("error");
      for (auto& row : table.rows) row.emplace_back();
    }
    table.rows[row_of_job.at(errors.integer(0))][*error_column] = errors.text(1);
  }
  transaction.commit();
  return table;
}

void Store::put_settled_bed(const std::string& settle_key, const std::string& blob) {
  std::lock_guard lock(impl_->mutex);
  Statement(impl_->db,
            "INSERT INTO settled_beds (settle_key, blob, created_unix_s) VALUES (?1, ?2, ?3) "
            "ON CONFLICT (settle_key) DO NOTHING",
            impl_->path)
      .bind(1, settle_key)
      .bind_blob(2, blob)
      .bind(3, now_unix_s())
      .run();
}

std::optional<std::string> Store::settled_bed(const std::string& settle_key) {
  std::lock_guard lock(impl_->mutex);
  Statement bed(impl_->db, "SELECT blob FROM settled_beds WHERE settle_key = ?1", impl_->path);
  bed.bind(1, settle_key);
  if (!bed.step()) return std::nullopt;
  return bed.blob(0);
}

}  // namespace granudamp::results
