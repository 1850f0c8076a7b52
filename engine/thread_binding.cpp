#include "thread_binding.hpp"

#include <omp.h>

#include <cstdlib>
#include <mutex>
#include <vector>

#ifdef __linux__
#include <pthread.h>
#include <sched.h>
#endif

namespace granudamp {

void bind_threads_once(int threads) {
#ifdef __linux__
  if (threads < 2 || std::getenv("OMP_PROC_BIND") || std::getenv("OMP_PLACES")) return;
  static std::mutex mutex;
  static int bound_for = 0;
  const std::lock_guard lock(mutex);
  if (bound_for == threads) return;
  cpu_set_t allowed;
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) return;
  std::vector<int> cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &allowed)) cpus.push_back(c);
  }
  if (static_cast<int>(cpus.size()) < threads) return;
#pragma omp parallel num_threads(threads)
  {
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(cpus[omp_get_thread_num()], &one);
    pthread_setaffinity_np(pthread_self(), sizeof one, &one);
  }
  bound_for = threads;
#else
  (void)threads;
#endif
}

}  // namespace granudamp
