#pragma once
// Design maps as documents and in the store (docs/design-curves.md "The map" and "Stored
// maps"): a bed's apparent-mass map (engine/design_curve.hpp) written as the JSON document
// of a map file, read back from one, kept in the store under the bed's identity, and put
// through a scene's link and excitation. What `granudamp characterise` and `predict` and
// the HTTP routes /v1/maps share, so that a map from a file and the same map from a store
// answer the same bytes.
#include <atomic>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/design_curve.hpp"
#include "engine/scene.hpp"
#include "results/store.hpp"

namespace granudamp::sweeper {

inline constexpr const char* kMapFormat = "granudamp-apparent-mass-map";
inline constexpr int kMapFormatVersion = 1;

// The bed a grid characterises: `scene` on the prescribed rig, with the excitation of the
// grid's first point. Every point sets its own excitation, so the scene's has no part in
// the map; fixing it makes two scenes that differ only there one bed.
DamperScene map_bed(const DamperScene& scene, const CharacteriseGrid& grid);

// A map's identity, made as a job's is (the canonical scene and the engine version,
// docs/sweeps.md), with the grid: hex SHA-256 of the bed's canonical JSON, the engine
// version and the grid's two axes. The same bed on the same grid by the same engine is one
// map.
std::string map_identity(const nlohmann::json& bed, const std::string& engine_version,
                         const CharacteriseGrid& grid);
// The identity of what a map document says it is (its bed, engine_version and grid);
// Error (refused) at the field that is missing or of the wrong type.
std::string map_identity(const nlohmann::json& document);

// The map document (the map file): format, engine_version, bed (the canonical rig scene
// that ran), granule_count and granule_mass_kg, the grid, one point per (frequency,
// acceleration) in frequency-major order, the settle report and the wall time; for a
// continuation, `continuation: true` and each point's hysteresis_kg.
nlohmann::json map_document(const Characterisation& c, const DamperScene& bed);
// The map a document holds. `origin` names the map in messages ("--map out/m.json",
// "map 3"): Error (refused) at the pointer of the field that is wrong, saying what is
// accepted; the map's own check of its grid as the cause of one naming `origin`.
ApparentMassMap map_of_document(const nlohmann::json& document, const std::string& origin);

struct CharacterisedMap {
  std::int64_t map_id = 0;
  // The answer is the map the store had for this bed on this grid: no DEM ran (unless
  // another process stored the same map while this call ran; the first stored is kept).
  bool reused = false;
  nlohmann::json document;
};
// `scene`'s bed characterised on `grid` and stored, or, when the store holds a map with
// the same identity, that map at once (reused). `on_point` as characterise_bed's.
CharacterisedMap characterise_into(
    results::Store& store, const DamperScene& scene, const CharacteriseGrid& grid,
    const RunOptions& options = {},
    const std::function<void(std::size_t, std::size_t, const CharacterisedPoint&)>& on_point = {});

// The map a finished sweep of rig runs measured (docs/design-curves.md "Characterising as
// a sweep"): a sweep on the prescribed link whose two axes are excitation.frequency_Hz and
// excitation.acceleration_m_s2 (a grid, one repeat), every job succeeded by this engine.
// Its jobs are the points `characterise` would run, from one shared settled bed, but
// scheduled as jobs: resumable after a kill, on a worker pool or a Slurm cluster. The map
// has the identity `characterise` gives the same bed on the same grid, and is stored under
// it (or the stored one answered: reused). Error (refused) at `at` naming what is wrong:
// no such sweep, other axes, a job not succeeded or not on the rig.
CharacterisedMap map_from_sweep(results::Store& store, std::int64_t sweep_id,
                                const std::string& at = "--sweep");

// A characterisation asked for where it cannot wait (POST /v1/maps): the stored map with
// the bed's identity at once, or a request queued (or the one already queued or running)
// for run_map_requests. The grid is checked as a map's (Error at /frequencies_Hz or
// /accelerations_m_s2) before anything is stored.
struct MapAsked {
  std::int64_t map_id = 0;      // the stored map, 0 if none yet
  std::int64_t request_id = 0;  // else the request that will make it
  bool queued = false;          // this call queued that request
};
MapAsked ask_for_map(results::Store& store, const DamperScene& scene, const CharacteriseGrid& grid);

// Runs the queued requests one at a time until `stop` (checked every 100 ms between them,
// and by the engine within a run): each bed characterised on its grid into the store (or
// answered by the map of its identity, stored meanwhile), the request then succeeded with
// the map's id or failed with the error. Requests left running by a server that stopped or
// died are queued again first; one running when `stop` rises goes back to queued.
void run_map_requests(const std::string& db_path, const std::atomic<bool>& stop, int threads);

// What `predict` answers for `scene`'s link and excitation from `map`: the first branch's
// transmissibility_dB, damping_effect_dB, link_amplitude_m, link_acceleration_m_s2,
// contact_force_amplitude_N, apparent_mass_kg and stable, `branches` (every branch, the
// same fields), bare_transmissibility_dB, frequency_Hz, source "design-curve" and
// map_engine_version. Error (refused) at /excitation/frequency_Hz or
// /excitation/acceleration_m_s2 outside the map, naming its range (predict_link).
nlohmann::json prediction_answer(const DamperScene& scene, const ApparentMassMap& map,
                                 const std::string& map_engine_version);
// The same from the branches predict_link found already (the fast path, which needs them
// for its error bar too, solves the fixed point once).
nlohmann::json prediction_answer(const DamperScene& scene, const std::vector<LinkPrediction>& branches,
                                 const std::string& map_engine_version);

}  // namespace granudamp::sweeper
