#pragma once
// What a (multi-fidelity) optimisation plans for each rung before anything runs: shared by
// the run (sweeper/optimise/optimisation.hpp, plan_rungs) and `granudamp plan`
// (sweeper/planning/plan_estimate.hpp), which includes only this.
#include <string>

namespace granudamp::sweeper {

struct RungPlan {
  std::string name;     // "grid at quick", "promoted to full", "polish at full", "confirm at full"
  int fidelity = 0;     // index into the description's fidelities (0 without)
  int evaluations = 0;  // planned design points (the polish: at most; the base scene: 0)
  int jobs = 0;         // the jobs they queue (band x runs each)
  double cpu_s = 0;     // predicted CPU time, each job costed as the base scene at that fidelity
  double job_cpu_s = 0;  // of one of its jobs
  int jobs_per_evaluation = 1;
  // The polish asks for one design at a time: its evaluations follow each other whatever
  // the workers; every other rung is one sweep, its jobs side by side.
  bool one_at_a_time = false;
};

// The wall time of a rung on `workers` workers of one thread each, from the cost model's CPU
// times (each job on its own core; what the machine's other work takes is not in it).
inline double rung_wall_s(const RungPlan& r, int workers) {
  const auto batches = [workers](int jobs) { return (jobs + workers - 1) / workers; };
  if (r.one_at_a_time) return r.evaluations * batches(r.jobs_per_evaluation) * r.job_cpu_s;
  return batches(r.jobs) * r.job_cpu_s;
}

}  // namespace granudamp::sweeper
