#pragma once
// OpenMP regions that cost nothing where they would run on one thread (internal to the
// engine). libgomp enters the kernel twice (two futex calls, about 2.3 us on this
// project's machines) for every parallel region it opens, even a region of one thread
// or one whose if clause is false. A step opens four (three integrator loops and the
// force loop), so a bed of a few dozen granules spent most of its step there
// (docs/performance.md "Small beds"). OpenMP has no way to say "no region at all", so
// these helpers decide before entering one.
#include <omp.h>

namespace granudamp {

// body(thread_id) on `threads` threads, or called inline as thread 0 when threads is 1:
// barriers and worksharing loops inside body then bind to no region and run as one
// thread's, the same work in the same order.
template <class Body>
void parallel_region(int threads, Body&& body) {
  if (threads <= 1) {
    body(0);
    return;
  }
#pragma omp parallel num_threads(threads)
  body(omp_get_thread_num());
}

// f(i) for i in [0, n), statically split over `threads` threads, or a plain loop where
// there is one thread or n is at most serial_up_to (too little work to share).
template <class F>
void parallel_for(int n, int threads, int serial_up_to, F&& f) {
  if (threads <= 1 || n <= serial_up_to) {
    for (int i = 0; i < n; ++i) f(i);
    return;
  }
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int i = 0; i < n; ++i) f(i);
}

}  // namespace granudamp
