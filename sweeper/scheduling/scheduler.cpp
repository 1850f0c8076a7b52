#include "sweeper/scheduling/scheduler.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "engine/simulate.hpp"
#include "sweeper/scheduling/job_runner.hpp"
#include "sweeper/sweeps/settled_beds.hpp"

namespace granudamp::sweeper {
namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// How often a heartbeat looks for cancellation, and how long an idle worker waits before
// it looks for work again (a job of another worker may still fail back to the queue).
constexpr auto kWatchInterval = 250ms;
constexpr auto kIdleWait = 200ms;

std::string host_name() {
  char name[256] = {};
  if (gethostname(name, sizeof name - 1) != 0) return "localhost";
  return name;
}

// The pools of this process that are running now, by number. Worker names are
// "HOST:PID:K:wN", K the pool's number: a pool started again in the same process (serve
// starts its pool again after a store error, e.g. a full disk while a result was being
// stored) tells its predecessor's jobs, which nobody is running any more, from a live
// pool's, and queues them again at once rather than after their lease.
class LivePools {
 public:
  int start() {
    const std::lock_guard lock(mutex_);
    live_.insert(next_);
    return next_++;
  }
  void end(int pool) {
    const std::lock_guard lock(mutex_);
    live_.erase(pool);
  }
  bool live(int pool) const {
    const std::lock_guard lock(mutex_);
    return live_.count(pool) != 0;
  }

 private:
  mutable std::mutex mutex_;
  std::set<int> live_;
  int next_ = 1;
};
LivePools live_pools;

std::string worker_name(int pool, int index) {
  return host_name() + ":" + std::to_string(getpid()) + ":" + std::to_string(pool) + ":w" +
         std::to_string(index);
}

// A number of at most 9 digits, or nullopt.
std::optional<long> small_number(const std::string& text) {
  if (text.empty() || text.size() > 9 ||
      text.find_first_not_of("0123456789") != std::string::npos) {
    return std::nullopt;
  }
  return std::stol(text);
}

// True if `worker` names a process on this host that no longer exists, or a pool of this
// process that has ended. A pid reused by another process reads as alive: the lease then
// expires as usual.
bool is_dead_local_worker(const std::string& worker) {
  const std::size_t first = worker.find(':');
  const std::size_t second = worker.find(':', first == std::string::npos ? first : first + 1);
  if (first == std::string::npos || second == std::string::npos) return false;
  if (worker.substr(0, first) != host_name()) return false;
  const std::optional<long> pid = small_number(worker.substr(first + 1, second - first - 1));
  if (!pid || *pid <= 0) return false;  // not a pid this host could have
  if (*pid == getpid()) {
    const std::size_t third = worker.find(':', second + 1);
    if (third == std::string::npos) return false;
    const std::optional<long> pool = small_number(worker.substr(second + 1, third - second - 1));
    return pool && !live_pools.live(static_cast<int>(*pool));
  }
  return kill(static_cast<pid_t>(*pid), 0) != 0 && errno == ESRCH;
}

// Shared by the workers of one run.
struct Pool {
  Pool(const std::string& path, std::int64_t sweep, const RunSettings& run_settings)
      : db_path(path), sweep_id(sweep), settings(run_settings) {}
  ~Pool() { live_pools.end(number); }
  Pool(const Pool&) = delete;
  Pool& operator=(const Pool&) = delete;
  const int number = live_pools.start();
  const std::string& db_path;
  std::int64_t sweep_id;
  const RunSettings& settings;
  SettledBedCache beds;
  std::atomic<int> finished_here{0};
  std::atomic<bool> abort{false};  // a worker's store failed: everyone stops
  // Raised when a worker puts a job down or stops: idle workers and the run's loop look
  // again at once rather than after their wait (a sweep of short jobs would otherwise
  // end up to kIdleWait after its last job).
  std::mutex activity_mutex;
  std::condition_variable activity;
  void notify_activity() {
    { const std::lock_guard lock(activity_mutex); }
    activity.notify_all();
  }
  void wait_for_activity(std::chrono::milliseconds at_most) {
    std::unique_lock lock(activity_mutex);
    activity.wait_for(lock, at_most);
  }
  std::mutex error_mutex;
  std::exception_ptr error;
  // The work (as SweepState counts it) that resumed jobs had done before their
  // checkpoints: done, but not in this run's time, so the time left leaves it out.
  std::mutex restored_mutex;
  double restored_cpu_s = 0;
  void add_restored(double cpu_s) {
    const std::lock_guard lock(restored_mutex);
    restored_cpu_s += cpu_s;
  }
  double restored() {
    const std::lock_guard lock(restored_mutex);
    return restored_cpu_s;
  }

  bool stop_requested() const {
    return abort.load() || (settings.stop != nullptr && settings.stop->load());
  }
};

// The job a worker is running, as its heartbeat sees it.
struct CurrentJob {
  std::mutex mutex;
  std::condition_variable changed;
  std::optional<std::int64_t> job_id;
  std::int64_t sweep_id = 0;  // the job's sweep
  double progress = 0;
  bool quit = false;
  std::atomic<bool> cancel{false};  // the engine's flag for this job
};

// Renews the lease of the worker's job every renew_every_s and raises its cancel flag
// when the sweep is cancelled, the lease is lost or the pool is asked to stop.
void heartbeat(Pool& pool, const std::string& worker, CurrentJob& current) {
  results::Store store(pool.db_path);
  std::optional<std::int64_t> renewed_job;
  Clock::time_point renewed_at{};
  std::unique_lock lock(current.mutex);
  while (!current.quit) {
    current.changed.wait_for(lock, kWatchInterval);
    if (current.quit || !current.job_id) continue;
    const std::int64_t job_id = *current.job_id;
    const std::int64_t sweep_id = current.sweep_id;
    const double progress = current.progress;
    lock.unlock();
    if (renewed_job != job_id) {
      renewed_job = job_id;  // claim_job gave it a fresh lease
      renewed_at = Clock::now();
    }
    bool lost = false;
    if (pool.stop_requested() || store.queue().sweep_cancelled(sweep_id)) {
      lost = true;
    } else if (Clock::now() - renewed_at >=
               std::chrono::duration<double>(pool.settings.renew_every_s)) {
      lost = !store.queue().renew_lease(job_id, worker, pool.settings.lease_s, progress);
      renewed_at = Clock::now();
    }
    lock.lock();
    if (lost && current.job_id == job_id) current.cancel = true;
  }
}

void work(Pool& pool, int index) {
  const std::string worker = worker_name(pool.number, index);
  results::Store store(pool.db_path);
  CurrentJob current;
  std::thread beat;
  try {
    beat = std::thread([&] {
      try {
        heartbeat(pool, worker, current);
      } catch (...) {
        const std::lock_guard lock(pool.error_mutex);
        if (!pool.error) pool.error = std::current_exception();
        pool.abort = true;
        current.cancel = true;
      }
    });
    while (!pool.stop_requested()) {
      std::optional<results::JobRecord> job =
          store.queue().claim_job(worker, pool.settings.lease_s, pool.sweep_id);
      if (!job) {
        if (!pool.settings.wait_for_work) {
          const results::SweepCounts counts = store.queue().counts(pool.sweep_id);
          if ((counts.queued == 0 && counts.running == 0) ||
              (pool.sweep_id != 0 && store.queue().sweep_cancelled(pool.sweep_id))) {
            break;
          }
        }
        pool.wait_for_activity(kIdleWait);  // others' jobs, or an expiring lease
        continue;
      }
      {
        const std::lock_guard lock(current.mutex);
        current.job_id = job->job_id;
        current.sweep_id = job->sweep_id;
        current.progress = 0;
        current.cancel = false;
      }
      JobSettings settings;
      settings.threads = pool.settings.threads_per_job;
      settings.share_settled_beds = pool.settings.share_settled_beds;
      settings.cancel = &current.cancel;
      // A resumed job's first progress is its checkpoint's: work done before this run.
      const double restorable_cpu_s = store.checkpoints().describe(job->job_id)
                                          ? store.queue().job_work_cpu_s(job->job_id, pool.sweep_id)
                                          : 0;
      settings.on_progress = [&current, &pool, restorable_cpu_s,
                              first = true](double fraction) mutable {
        if (first && restorable_cpu_s > 0) pool.add_restored(fraction * restorable_cpu_s);
        first = false;
        const std::lock_guard lock(current.mutex);
        current.progress = fraction;
      };
      settings.checkpoint_interval_s = pool.settings.checkpoint_interval_s;
      settings.stopping = [&pool] { return pool.stop_requested(); };
      settings.save_checkpoint = [&](const std::string& blob, const CheckpointInfo& info) {
        store.checkpoints().put(job->job_id, worker, {blob, info.phase, info.step, worker, 0});
        static const std::function<void(const CheckpointInfo&)> pause = pause_after_checkpoint();
        if (pause) pause(info);  // tests only (job_runner.hpp)
      };
      if (std::optional<results::StoredCheckpoint> latest = store.checkpoints().find(job->job_id))
        settings.resume_checkpoint = std::move(latest->blob);
      settings.log = [](const std::string& line) {
        std::fprintf(stderr, "granudamp: %s\n", line.c_str());
      };
      std::optional<results::JobOutput> output;
      std::optional<std::string> failure;
      bool cancelled = false;
      try {
        output = run_job(*job, store, pool.beds, settings);
      } catch (const Cancelled&) {
        cancelled = true;
      } catch (const std::exception& e) {
        failure = e.what();
      }
      {
        const std::lock_guard lock(current.mutex);
        current.job_id.reset();
      }
      // finish_job and fail_job write nothing if the lease is no longer this worker's.
      if (output) {
        if (store.queue().finish_job(job->job_id, worker, *output)) ++pool.finished_here;
      } else if (failure) {
        if (store.queue().fail_job(job->job_id, worker, *failure)) ++pool.finished_here;
      } else if (cancelled && pool.stop_requested()) {
        store.queue().release_job(job->job_id, worker);
      }
      // Cancelled otherwise: the sweep was cancelled (the job already is) or the lease
      // went to someone else; either way the job is no longer this worker's.
      pool.notify_activity();
    }
  } catch (...) {
    const std::lock_guard lock(pool.error_mutex);
    if (!pool.error) pool.error = std::current_exception();
    pool.abort = true;
  }
  {
    const std::lock_guard lock(current.mutex);
    current.quit = true;
  }
  current.changed.notify_all();
  if (beat.joinable()) beat.join();
}

SweepProgress progress_of(results::Store& store, Pool& pool, Clock::time_point started,
                          const results::SweepState& at_start) {
  SweepProgress p;
  const results::SweepState state = store.queue().sweep_state(pool.sweep_id);
  p.counts = state.counts;
  p.finished_here = pool.finished_here.load();
  p.elapsed_s = std::chrono::duration<double>(Clock::now() - started).count();
  // The work done since this run started (by every worker of the sweep), in predicted CPU
  // seconds, at this run's rate; the running jobs' progress is the one their last lease
  // renewal stored, and what resumed jobs restored from their checkpoints is not this
  // run's work.
  p.eta_s = time_left_s(p.elapsed_s, state.done_cpu_s() - at_start.done_cpu_s() - pool.restored(),
                        state.left_cpu_s);
  return p;
}

}  // namespace

double time_left_s(double elapsed_s, double done_cpu_s, double left_cpu_s) {
  if (!(left_cpu_s > 0)) return 0;
  if (!(done_cpu_s >= 0.02 * (done_cpu_s + left_cpu_s)) || !(elapsed_s > 0)) return -1;
  return elapsed_s / done_cpu_s * left_cpu_s;
}

RunEnd LocalScheduler::run(const std::string& db_path, std::int64_t sweep_id,
                           const RunSettings& settings, const ProgressCallback& progress) {
  results::Store store(db_path);
  const results::JobFilter running{sweep_id, results::JobStatus::running};
  for (std::int64_t after = 0;;) {
    const std::vector<results::JobRecord> page = store.queue().jobs_after(running, after, 1000);
    if (page.empty()) break;
    for (const results::JobRecord& job : page) {
      if (is_dead_local_worker(job.worker)) store.queue().release_job(job.job_id, job.worker);
    }
    after = page.back().job_id;
  }

  Pool pool(db_path, sweep_id, settings);
  const results::SweepState at_start = store.queue().sweep_state(sweep_id);
  const Clock::time_point started = Clock::now();
  std::vector<std::thread> workers;
  std::atomic<int> running_workers{std::max(1, settings.workers)};
  for (int i = 0; i < std::max(1, settings.workers); ++i) {
    workers.emplace_back([&pool, &running_workers, i] {
      work(pool, i);
      --running_workers;
      pool.notify_activity();
    });
  }
  Clock::time_point last_report{};
  while (running_workers.load() > 0) {
    pool.wait_for_activity(kProgressInterval / 10);
    if (progress && Clock::now() - last_report >= kProgressInterval) {
      last_report = Clock::now();
      try {
        progress(progress_of(store, pool, started, at_start));
      } catch (...) {
        pool.abort = true;  // e.g. the store is gone; the workers will say so too
      }
    }
  }
  for (std::thread& t : workers) t.join();
  if (pool.error) std::rethrow_exception(pool.error);
  if (progress) progress(progress_of(store, pool, started, at_start));
  if (settings.stop != nullptr && settings.stop->load()) return RunEnd::stopped;
  if (sweep_id != 0 && store.queue().sweep_cancelled(sweep_id)) return RunEnd::cancelled;
  return RunEnd::finished;
}

}  // namespace granudamp::sweeper
