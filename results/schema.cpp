#include "results/schema.hpp"

#include <array>
#include <stdexcept>
#include <string>

#include "results/fields.hpp"

namespace granudamp::results::schema {
namespace {

// Version 1: the tables. Times are Unix seconds (REAL); a column that only has a value in
// some states is NULL outside them. The CHECKs are the invariants the store's methods
// keep, so a bug or a hand edit in the sqlite3 shell that breaks one fails loudly.
constexpr std::string_view kTables = R"sql(
CREATE TABLE sweeps (
  id               INTEGER PRIMARY KEY,
  name             TEXT NOT NULL CHECK (name <> ''),
  description_json TEXT NOT NULL
                   CONSTRAINT description_json_is_json CHECK (json_valid(description_json)),
  description_hash TEXT NOT NULL,  -- sha256_hex(description_json): name + hash is the resume key
  created_unix_s   REAL NOT NULL,
  cancelled        INTEGER NOT NULL DEFAULT 0 CHECK (cancelled IN (0, 1)),
  UNIQUE (name, description_hash)
);

CREATE TABLE jobs (
  id                   INTEGER PRIMARY KEY,  -- increases in expansion order
  sweep_id             INTEGER NOT NULL REFERENCES sweeps (id) ON DELETE CASCADE,
  job_index            INTEGER NOT NULL,     -- position in the sweep's expansion
  repeat               INTEGER NOT NULL DEFAULT 0,
  identity             TEXT NOT NULL CHECK (identity <> ''),
  -- json_valid: results_view reads the scene with json_extract, which fails on bad JSON.
  scene_json           TEXT NOT NULL CONSTRAINT scene_json_is_json CHECK (json_valid(scene_json)),
  settle_key           TEXT,
  status               TEXT NOT NULL DEFAULT 'queued'
                       CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  attempts             INTEGER NOT NULL DEFAULT 0 CHECK (attempts >= 0),
  progress             REAL NOT NULL DEFAULT 0 CHECK (progress BETWEEN 0 AND 1),
  reused               INTEGER NOT NULL DEFAULT 0 CHECK (reused IN (0, 1)),
  reused_from          INTEGER REFERENCES jobs (id),
  error                TEXT,
  worker               TEXT,  -- who holds (or last held) the lease
  lease_expires_unix_s REAL,
  queued_unix_s        REAL NOT NULL,
  started_unix_s       REAL,
  finished_unix_s      REAL,
  UNIQUE (sweep_id, job_index),
  CONSTRAINT reused_has_source CHECK ((reused = 1) = (reused_from IS NOT NULL)),
  CONSTRAINT running_has_lease
    CHECK (status <> 'running' OR (worker IS NOT NULL AND lease_expires_unix_s IS NOT NULL))
);
-- claim_job: the oldest queued job, of one sweep or of all; and the running jobs whose
-- lease has expired (as many as there are workers, so no index on the lease).
CREATE INDEX jobs_by_status ON jobs (status, sweep_id, job_index);
-- create_sweep and finish_job: a succeeded job with the same identity.
CREATE INDEX jobs_by_identity ON jobs (identity, status);
-- the foreign key reused_from, checked when a job is deleted.
CREATE INDEX jobs_by_reused_from ON jobs (reused_from) WHERE reused_from IS NOT NULL;

-- The swept parameters of each job, in the order of the sweep's axes (position).
CREATE TABLE job_parameters (
  job_id   INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  path     TEXT NOT NULL,  -- dotted scene path, e.g. granules.mass_kg
  position INTEGER NOT NULL,
  value    REAL NOT NULL,
  PRIMARY KEY (job_id, path)
) WITHOUT ROWID;

-- A succeeded job's output. A reused job has none of its own: it points at its source.
CREATE TABLE results (
  job_id      INTEGER PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  result_json TEXT NOT NULL,
  wall_time_s REAL NOT NULL
);
-- Every scalar of result_json by dotted name (transmissibility_dB, energy.dissipated_normal_J).
CREATE TABLE result_scalars (
  job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  name   TEXT NOT NULL,
  value  REAL NOT NULL,
  PRIMARY KEY (job_id, name)
) WITHOUT ROWID;
-- t, z1, z2, floor, ceiling and wall force per sample, encoded by results/series_codec.hpp.
CREATE TABLE series (
  job_id INTEGER PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  blob   BLOB NOT NULL
);

-- Settled packings shared by jobs whose settle inputs agree (opaque to the store).
CREATE TABLE settled_beds (
  settle_key     TEXT PRIMARY KEY,
  blob           BLOB NOT NULL,
  created_unix_s REAL NOT NULL
);
)sql";

// Version 2: the flat view for the sqlite3 shell. Kept apart from the tables so that a
// change to it is a step that drops and recreates it, never touching data.
//
// Parameters come from the job's scene, so they exist for every job, swept or not, queued
// or done. Where the scene gives one of a group of alternatives, the others are derived:
// acceleration and amplitude from each other (A = a (2 pi f)^2, docs/scenes.md), granule
// mass and count from the engine's realised granule_mass_kg / granule_count once the job
// has a result. A reused job shows its source's figures.
constexpr std::string_view kResultsView = R"sql(
CREATE VIEW results_view AS
SELECT
  j.id AS job_id,
  j.sweep_id,
  j.status,
  j.reused,
  COALESCE(json_extract(j.scene_json, '$.granules.mass_kg'),
           (SELECT value FROM result_scalars
             WHERE job_id = j.source_id AND name = 'granule_mass_kg')) AS granules_mass_kg,
  json_extract(j.scene_json, '$.granules.fill_ratio') AS granules_fill_ratio,
  COALESCE(json_extract(j.scene_json, '$.granules.count'),
           CAST((SELECT value FROM result_scalars
                  WHERE job_id = j.source_id AND name = 'granule_count') AS INTEGER))
    AS granules_count,
  COALESCE(json_extract(j.scene_json, '$.excitation.acceleration_m_s2'),
           json_extract(j.scene_json, '$.excitation.amplitude_m')
             * (6.283185307179586 * json_extract(j.scene_json, '$.excitation.frequency_Hz'))
             * (6.283185307179586 * json_extract(j.scene_json, '$.excitation.frequency_Hz')))
    AS excitation_acceleration_m_s2,
  COALESCE(json_extract(j.scene_json, '$.excitation.amplitude_m'),
           json_extract(j.scene_json, '$.excitation.acceleration_m_s2')
             / (6.283185307179586 * json_extract(j.scene_json, '$.excitation.frequency_Hz'))
             / (6.283185307179586 * json_extract(j.scene_json, '$.excitation.frequency_Hz')))
    AS excitation_amplitude_m,
  json_extract(j.scene_json, '$.excitation.frequency_Hz') AS excitation_frequency_Hz,
  json_extract(j.scene_json, '$.link.length_m') AS link_length_m,
  json_extract(j.scene_json, '$.granules.friction_wall') AS granules_friction_wall,
  json_extract(j.scene_json, '$.granules.friction_granule') AS granules_friction_granule,
  json_extract(j.scene_json, '$.granules.diameter_m') AS granules_diameter_m,
  json_extract(j.scene_json, '$.numerics.seed') AS numerics_seed,
  (SELECT value FROM result_scalars
    WHERE job_id = j.source_id AND name = 'transmissibility_dB') AS transmissibility_dB,
  (SELECT value FROM result_scalars
    WHERE job_id = j.source_id AND name = 'bare_transmissibility_dB') AS bare_transmissibility_dB,
  (SELECT value FROM result_scalars
    WHERE job_id = j.source_id AND name = 'damping_effect_dB') AS damping_effect_dB,
  CAST((SELECT value FROM result_scalars
         WHERE job_id = j.source_id AND name = 'steps') AS INTEGER) AS steps,
  r.wall_time_s
FROM (SELECT *, COALESCE(reused_from, id) AS source_id FROM jobs) AS j
LEFT JOIN results AS r ON r.job_id = j.source_id;
)sql";

// Version 3: answers to POST requests that carried an Idempotency-Key (the HTTP API,
// docs/api.md). A repeat of the request with the same key gets the stored answer; the
// same key with another request is refused (request_hash differs). The server reads and
// writes it (server/idempotency_keys.cpp); the store only made it, in this step.
constexpr std::string_view kIdempotencyKeys = R"sql(
CREATE TABLE idempotency_keys (
  key            TEXT NOT NULL CHECK (key <> ''),
  scope          TEXT NOT NULL,  -- method and path, e.g. "POST /v1/sweeps"
  request_hash   TEXT NOT NULL,  -- sha256_hex of the request body
  status         INTEGER NOT NULL CHECK (status BETWEEN 100 AND 599),
  body           TEXT NOT NULL,
  location       TEXT,
  created_unix_s REAL NOT NULL,
  PRIMARY KEY (scope, key)
) WITHOUT ROWID;
)sql";

// Version 4: design optimisations (docs/optimise.md). One row per optimisation, one per
// evaluated design point, each written as the evaluation ends. An evaluation's jobs are
// an ordinary sweep (sweep_id), so they are reused by identity like any other job.
constexpr std::string_view kOptimisations = R"sql(
CREATE TABLE optimisations (
  id               INTEGER PRIMARY KEY,
  name             TEXT NOT NULL CHECK (name <> ''),
  -- the checked description in normal form (scene inline, `set` applied): what a run reads
  description_json TEXT NOT NULL
                   CONSTRAINT optimisation_description_is_json CHECK (json_valid(description_json)),
  description_hash TEXT NOT NULL,  -- sha256_hex(description_json): name + hash is the resume key
  status           TEXT NOT NULL DEFAULT 'queued'
                   CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  cancelled        INTEGER NOT NULL DEFAULT 0 CHECK (cancelled IN (0, 1)),
  error            TEXT,
  -- the base scene's evaluation (objective, scatter, constraints, sweep_id, error), or NULL
  base_json        TEXT CONSTRAINT base_is_json CHECK (base_json IS NULL OR json_valid(base_json)),
  best_evaluation  INTEGER,  -- the evaluation of the best feasible design so far, or NULL
  created_unix_s   REAL NOT NULL,
  started_unix_s   REAL,
  finished_unix_s  REAL,
  UNIQUE (name, description_hash)
);

CREATE TABLE optimisation_iterations (
  optimisation_id  INTEGER NOT NULL REFERENCES optimisations (id) ON DELETE CASCADE,
  evaluation       INTEGER NOT NULL CHECK (evaluation >= 1),  -- 1, 2, ... in the order run
  design_json      TEXT NOT NULL CONSTRAINT design_is_json CHECK (json_valid(design_json)),
  objective        REAL,  -- NULL when the evaluation failed
  scatter          REAL,  -- standard deviation of the objective over the repeats
  constraints_json TEXT NOT NULL CONSTRAINT constraints_are_json CHECK (json_valid(constraints_json)),
  feasible         INTEGER NOT NULL CHECK (feasible IN (0, 1)),
  best_so_far      REAL,  -- the best feasible objective up to here, NULL while none
  sweep_id         INTEGER REFERENCES sweeps (id),
  error            TEXT,
  created_unix_s   REAL NOT NULL,
  PRIMARY KEY (optimisation_id, evaluation)
) WITHOUT ROWID;
)sql";

// Version 5: the Slurm task that runs each job sent to a cluster (docs/cluster.md). The
// process that owns the store submits the tasks and is the store's only writer; these rows
// let it, restarted after a crash, find its tasks in Slurm again instead of running the
// jobs twice. A row belongs to the job's attempt `attempt`: one of an earlier attempt is
// history, not a task to follow.
constexpr std::string_view kSlurmTasks = R"sql(
CREATE TABLE slurm_tasks (
  job_id           INTEGER PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  task             TEXT NOT NULL CHECK (task <> ''),  -- "ARRAYID_INDEX", as squeue names it
  settle_task      TEXT,  -- the settle task it waits for (--dependency=afterok), or NULL
  attempt          INTEGER NOT NULL CHECK (attempt >= 1),
  submitted_unix_s REAL NOT NULL
);
)sql";

// Version 6: results_view gains the split of the damping effect into added mass and
// dissipation (engine/rigid_mass.hpp), placed after damping_effect_dB. Written as version
// 2's view with the columns inserted, so the two cannot drift apart in their other
// columns. NULL for results written before the engine computed the split.
std::string results_view_with_mass_split() {
  std::string view = "DROP VIEW results_view;\n" + std::string(kResultsView);
  const std::string anchor =
      "  CAST((SELECT value FROM result_scalars\n         WHERE job_id = "
      "j.source_id AND name = 'steps')";
  std::string columns;
  for (const char* name : {"rigid_mass_transmissibility_dB", "rigid_mass_damping_effect_dB",
                           "dissipative_damping_effect_dB"}) {
    columns += "  (SELECT value FROM result_scalars\n    WHERE job_id = j.source_id AND name = '" +
               std::string(name) + "') AS " + name + ",\n";
  }
  const std::size_t at = view.find(anchor);
  if (at == std::string::npos) throw std::logic_error("results_view: the steps column moved");
  view.insert(at, columns);
  return view;
}

// Version 7: a SHA-256 over each stored result and series (results/integrity.hpp), so that
// a changed byte is reported when it is read instead of served. Filled here for what is
// already stored, with the function granudamp_sha256 that every connection registers.
constexpr std::string_view kChecksums = R"sql(
ALTER TABLE results ADD COLUMN result_sha256 TEXT;
UPDATE results SET result_sha256 = granudamp_sha256(result_json);
ALTER TABLE series ADD COLUMN blob_sha256 TEXT;
UPDATE series SET blob_sha256 = granudamp_sha256(blob);
)sql";

// Version 9: each job's predicted CPU time (the cost model's, docs/performance.md), so
// that the time a sweep has left weighs a job by its size, not as one of n equal parts.
// NULL for jobs queued before, and for jobs whose cost was not predicted.
constexpr std::string_view kPredictedCost = R"sql(
ALTER TABLE jobs ADD COLUMN predicted_cpu_s REAL CHECK (predicted_cpu_s > 0);
)sql";

// Version 10: each unfinished job's latest checkpoint (results/checkpoints.hpp). The blob
// carries its own checksum (engine/checkpoint.hpp), which the engine checks before using
// it, so the store keeps no SHA-256 of it.
constexpr std::string_view kCheckpoints = R"sql(
CREATE TABLE checkpoints (
  job_id         INTEGER PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  worker         TEXT NOT NULL,  -- who wrote it, holding the job's lease
  phase          TEXT NOT NULL CHECK (phase IN ('settle', 'excite')),
  step           INTEGER NOT NULL CHECK (step >= 0),
  blob           BLOB NOT NULL,
  written_unix_s REAL NOT NULL
);
)sql";

// Version 11: each result's warnings (the engine's stats.warnings: a steady state not
// reached, an error bar wider than the target; engine/uncertainty.hpp) beside its JSON, so
// that every table shows them without parsing each result (docs/results.md "The error
// bar"). A JSON array of texts, filled here for what is already stored.
constexpr std::string_view kWarnings = R"sql(
ALTER TABLE results ADD COLUMN warnings TEXT;
UPDATE results SET warnings = COALESCE(json_extract(result_json, '$.warnings'), '[]');
)sql";

// Version 12: what an evaluation of a noise- and fidelity-aware optimisation is
// (docs/optimise.md "Noise and fidelity"): the combined standard uncertainty of its
// objective, the fidelity it ran at, the runs it averages, its stage, and the CPU time the
// cost model predicted for the jobs it queued (what its CPU-hour budget is charged).
// Evaluations stored before have NULL, 0, 1, '' and 0.
constexpr std::string_view kIterationNoise = R"sql(
ALTER TABLE optimisation_iterations ADD COLUMN uncertainty REAL CHECK (uncertainty IS NULL OR uncertainty >= 0);
ALTER TABLE optimisation_iterations ADD COLUMN fidelity INTEGER NOT NULL DEFAULT 0 CHECK (fidelity >= 0);
ALTER TABLE optimisation_iterations ADD COLUMN repeats INTEGER NOT NULL DEFAULT 1 CHECK (repeats >= 1);
ALTER TABLE optimisation_iterations ADD COLUMN stage TEXT NOT NULL DEFAULT ''
  CHECK (stage IN ('', 'grid', 'promoted', 'polish', 'confirm'));
ALTER TABLE optimisation_iterations ADD COLUMN planned_cpu_s REAL NOT NULL DEFAULT 0 CHECK (planned_cpu_s >= 0);
)sql";

// Version 13: design maps (docs/design-curves.md "Stored maps"): each bed's apparent-mass
// map as `granudamp characterise` wrote it, under its identity (the hash of the canonical
// rig scene, the engine version and the grid), so that characterising the same bed on the
// same grid again answers the stored map. The document holds the grid and the points;
// design_map_points reads them out of it for the sqlite3 shell, so the two cannot disagree.
// map_requests: the characterisations the HTTP API queues.
constexpr std::string_view kDesignMaps = R"sql(
CREATE TABLE design_maps (
  id             INTEGER PRIMARY KEY,
  identity       TEXT NOT NULL UNIQUE CHECK (identity <> ''),
  engine_version TEXT NOT NULL,
  map_json       TEXT NOT NULL CONSTRAINT map_json_is_json CHECK (json_valid(map_json)),
  map_sha256     TEXT NOT NULL,  -- granudamp_sha256(map_json), checked when it is read
  created_unix_s REAL NOT NULL
);
CREATE VIEW design_map_points AS
SELECT
  m.id AS map_id,
  CAST(p.key AS INTEGER) AS point,
  json_extract(p.value, '$.frequency_Hz') AS frequency_Hz,
  json_extract(p.value, '$.acceleration_m_s2') AS acceleration_m_s2,
  json_extract(p.value, '$.in_phase_kg') AS in_phase_kg,
  json_extract(p.value, '$.dissipative_kg') AS dissipative_kg,
  json_extract(p.value, '$.uncertainty_kg') AS uncertainty_kg,
  json_extract(p.value, '$.dissipated_power_W') AS dissipated_power_W,
  json_extract(p.value, '$.steady_state_reached') AS steady_state_reached,
  json_extract(p.value, '$.wall_time_s') AS wall_time_s
FROM design_maps AS m, json_each(m.map_json, '$.points') AS p;
-- Characterisations asked for over HTTP (POST /v1/maps), run one at a time by the server;
-- at most one queued or running per identity. A succeeded one names the map it made.
CREATE TABLE map_requests (
  id              INTEGER PRIMARY KEY,
  identity        TEXT NOT NULL CHECK (identity <> ''),
  bed_json        TEXT NOT NULL CONSTRAINT map_request_bed_is_json CHECK (json_valid(bed_json)),
  grid_json       TEXT NOT NULL CONSTRAINT map_request_grid_is_json CHECK (json_valid(grid_json)),
  status          TEXT NOT NULL DEFAULT 'queued'
                  CHECK (status IN ('queued', 'running', 'succeeded', 'failed')),
  map_id          INTEGER REFERENCES design_maps (id),
  error           TEXT,
  created_unix_s  REAL NOT NULL,
  started_unix_s  REAL,
  finished_unix_s REAL,
  CONSTRAINT succeeded_has_map CHECK ((status = 'succeeded') = (map_id IS NOT NULL))
);
CREATE UNIQUE INDEX map_requests_open ON map_requests (identity)
  WHERE status IN ('queued', 'running');
)sql";

}  // namespace

std::string results_view_from_field_list() {
  return "DROP VIEW IF EXISTS results_view;\n" + fields::results_view_sql();
}

std::span<const Migration> migrations() {
  static const std::string view_v6 = results_view_with_mass_split();
  // Version 8: results_view made from the field list (results/fields.hpp), with the
  // columns of version 6. Later changes to the list need no step of their own: Store
  // remakes the view from the list when it opens a file whose view differs.
  static const std::string view_v8 = results_view_from_field_list();
  static const std::array<Migration, 13> all = {{
      {1, "create the tables", kTables},
      {2, "create results_view", kResultsView},
      {3, "create idempotency_keys", kIdempotencyKeys},
      {4, "create the optimisation tables", kOptimisations},
      {5, "create slurm_tasks", kSlurmTasks},
      {6, "results_view: the damping effect split into mass and dissipation", view_v6},
      {7, "checksums over stored results and series", kChecksums},
      {8, "results_view made from the field list", view_v8},
      {9, "each job's predicted CPU time", kPredictedCost},
      {10, "create checkpoints", kCheckpoints},
      {11, "each result's warnings", kWarnings},
      {12, "optimisation evaluations: uncertainty, fidelity, repeats, stage", kIterationNoise},
      {13, "create design_maps and map_requests", kDesignMaps},
  }};
  return all;
}

}  // namespace granudamp::results::schema
