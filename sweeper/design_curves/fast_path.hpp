#pragma once
// The fast path (docs/design-curves.md "The fast path"): the jobs of a sweep, or of an
// optimisation's evaluations, whose variables are only the link and the excitation,
// answered from a stored design map by the link's closed form, in milliseconds, instead of
// a DEM run. Each answer is marked source "design-curve" with the map, and carries an error
// bar made of the map's own uncertainty and the map's measured error against the coupled
// DEM runs of its bed that the same store holds (validate_map): never an assumed one.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "engine/design_curve.hpp"
#include "results/store.hpp"
#include "sweeper/sweeps/sweep.hpp"

namespace granudamp::sweeper {

// One coupled run of the map's bed, predicted from the map.
struct ValidationPoint {
  std::int64_t job_id = 0;
  std::string link_model;
  double link_mass_kg = 0;
  double frequency_Hz = 0, acceleration_m_s2 = 0;  // the run's excitation
  double coupled_damping_effect_dB = 0, coupled_link_amplitude_m = 0;
  double coupled_wall_time_s = 0;
  std::string engine_version;  // of the coupled run (the map's may be another)
  // The prediction (the branch nearest the run's link amplitude, where there are several:
  // the run rang up to one of them) and its error, predicted - coupled; none where the map
  // refused the point (outside its range: `refused` says why).
  std::optional<double> predicted_damping_effect_dB, predicted_link_amplitude_m, error_dB;
  int branches = 0;
  std::string refused;
};

// A map measured against the coupled runs of its bed in a store: every succeeded DEM job of
// the same bed (bed_key), on a base-excited or two-isolator link.
struct MapValidation {
  std::vector<ValidationPoint> points;
  int compared = 0;                         // points the map answered
  std::optional<double> max_abs_error_dB;   // over those; none if there are none
  std::optional<double> rms_error_dB;
  double coupled_wall_time_s = 0;           // what the compared runs cost
  double map_wall_time_s = 0;               // what the map cost
};

// What a bed is, for the fast path: the scene reduced to what settling depends on
// (engine/simulate.hpp settle_inputs: granules, packing, bore and length, walls, friction,
// restitution, effects, contact) without its numerics (seed, time step, settle numerics),
// as canonical scene JSON. Two scenes with one bed_key hold the same bed up to its random
// realisation and the numerics that ran it: a map of one answers the other, and their
// coupled runs measure it, their seed scatter and setting error counted in that measure.
std::string bed_key(const Scene& scene);

// A stored map ready to answer jobs: what it is, its bed, and its validation.
struct DesignCurveSource {
  std::int64_t map_id = 0;
  std::string identity, engine_version;
  std::string bed_key;
  nlohmann::json bed;  // the canonical rig scene the map ran
  ApparentMassMap map;
  MapValidation validation;
};

// Map `map_id` of the store, checked and validated: Error (refused) at `at` when the store
// has no such map, and at the map's field when its document is no map.
DesignCurveSource design_curve_source(results::Store& store, std::int64_t map_id,
                                      const std::string& at = "/design_map");

// The map (`document`, its stored document, and `map`, what it holds) measured against the
// coupled runs of its bed in `store`.
MapValidation validate_map(results::Store& store, const ApparentMassMap& map,
                           const nlohmann::json& document);
nlohmann::json validation_json(const MapValidation& v);

// Answers every job of `jobs` from `source`: its record's output (results::NewJob::answered:
// the prediction's result JSON and scalars), an identity of its own (of the scene, the map
// and its validation as it stands: never a DEM job's), no settle key (nothing is settled)
// and no predicted CPU time. Error, blamed on the sweep's field (blamed_on_sweep), for a job
// whose bed is not the map's (naming the first field that differs) or that the map refuses
// (outside its range).
void answer_from_map(const Sweep& sweep, std::vector<Job>& jobs, const DesignCurveSource& source);

// Where `sweep` has a design map (Sweep::design_map), its jobs answered from the store's
// map (design_curve_source, answer_from_map); nothing where it has none. With "auto"
// (Sweep::design_map_auto): the first offered map that fits (design_map_offers), else
// nothing (the jobs run as DEM). Returns the map that answered, 0 if none.
std::int64_t answer_design_curve_jobs(results::Store& store, const Sweep& sweep,
                                      std::vector<Job>& jobs);

// A stored design map that could answer a sweep instead of DEM runs (design_map_offers):
// its measured error against the coupled runs of its bed, and whether that fits the
// accuracy the sweep's scene asks for (numerics.accuracy_dB).
struct DesignMapOffer {
  std::int64_t map_id = 0;
  int compared = 0;                        // coupled runs it was measured against
  std::optional<double> max_abs_error_dB;  // over them
  std::optional<double> target_dB;         // the scene's numerics.accuracy_dB, if any
  bool fits = false;                       // measured, and max_abs_error_dB <= target_dB
};

// The stored maps of `store` that answer every job of `sweep` (ignoring its own
// design_map): its axes only of the link and the excitation, one repeat, its bed a map's,
// every point inside that map; in map order, each with its measured error. None for
// anything else: the accuracy planner's offer of the fast path, and what "auto" picks from.
std::vector<DesignMapOffer> design_map_offers(results::Store& store, const Sweep& sweep);

// What a fast-path job's result holds beside prediction_answer's: source, map_id,
// map_identity, the error bar (damping_effect_uncertainty_dB, transmissibility_
// uncertainty_dB, and their terms under `uncertainty`), the validation's summary, warnings.
nlohmann::json design_curve_result(const DamperScene& scene, const DesignCurveSource& source);

}  // namespace granudamp::sweeper
