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
};

}  // namespace granudamp::sweeper
