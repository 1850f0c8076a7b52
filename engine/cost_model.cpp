// The accuracy planner's cost model (docs/accuracy.md "Cost model"), measured by
// scripts/make_cost_model.sh; do not edit by hand: run it again on the machine whose
// CPU time the planner should predict.
#include "accuracy_plan.hpp"

namespace granudamp {

const CostModel& cost_model() {
  static const CostModel model{
      1.594e+07, 2.67e-06,
      "bench/cost_model_bench, CPU time of one thread, quick scene at 155/582/1551 granules (3 "
      "runs), 2026-12-16 on AMD EPYC (load average 0.53)"};
  return model;
}

}  // namespace granudamp
