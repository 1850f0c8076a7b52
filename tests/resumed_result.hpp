#pragma once
// What the checkpoint tests of real processes (local workers, serve, Slurm tasks) assert
// of a job that was interrupted and resumed: the uninterrupted run's result, bit for bit.
#include <gtest/gtest.h>

#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "results/store.hpp"

namespace granudamp::testing {

// Job 1 of `store` succeeded; its result says it resumed at `resumed_at_step` and equals
// `reference` (the uninterrupted run's) in everything but what measures the process (wall
// times, the rate, the step it resumed at); its series equals `reference_series` bit for
// bit; its checkpoint went with the stored result.
inline void expect_resumed_to_reference(results::Store& store, long resumed_at_step,
                                        const nlohmann::json& reference,
                                        const std::vector<double>& reference_series) {
  const std::optional<results::JobRecord> job = store.queue().job(1);
  ASSERT_TRUE(job);
  ASSERT_EQ(job->status, results::JobStatus::succeeded) << job->error;
  nlohmann::json result = nlohmann::json::parse(*store.results().result_json(1));
  EXPECT_EQ(result.value("resumed_at_step", -1L), resumed_at_step);
  nlohmann::json expected = reference;
  for (nlohmann::json* r : {&result, &expected}) {
    for (const char* wall : {"wall_time_s", "particle_steps_per_s", "resumed_at_step"})
      r->erase(wall);
  }
  EXPECT_EQ(result.dump(), expected.dump()) << "numbers print to 17 digits: equal text, equal bits";
  const std::vector<double> series = store.results().series(1);
  ASSERT_EQ(series.size(), reference_series.size());
  EXPECT_EQ(std::memcmp(series.data(), reference_series.data(), series.size() * sizeof(double)), 0);
  EXPECT_FALSE(store.checkpoints().find(1)) << "deleted with the stored result";
}

}  // namespace granudamp::testing
