#pragma once
// The states of a job and of an optimisation: one word list, one enum.
#include <optional>
#include <string>

namespace granudamp::results {

// queued (not started, or stopped and resumable), running, succeeded, failed (the run
// broke; for an optimisation also: no feasible design), cancelled.
enum class JobStatus { queued, running, succeeded, failed, cancelled };
const char* to_string(JobStatus status);
// The status named `text` ("queued", ...), nullopt if none is.
std::optional<JobStatus> parse_job_status(const std::string& text);
// succeeded, failed or cancelled: nothing more will happen.
inline bool is_end_state(JobStatus status) {
  return status == JobStatus::succeeded || status == JobStatus::failed ||
         status == JobStatus::cancelled;
}

}  // namespace granudamp::results
