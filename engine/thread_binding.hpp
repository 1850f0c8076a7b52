#pragma once
// Binds the engine's OpenMP threads to cores, as OMP_PROC_BIND=true would, unless the
// user chose a binding (OMP_PROC_BIND or OMP_PLACES set). Unbound, the two threads of a
// 2-core run migrate and share cores: measured 7.7e6 against 1.2e7 particle-steps/s on
// the reference bed (docs/performance.md). libgomp reads those variables only at start-up,
// so the engine pins the team itself.
namespace granudamp {

// Pins thread k of a team of `threads` to the k-th CPU the process may run on; does
// nothing for one thread, for more threads than CPUs, or if the user set a binding.
void bind_threads_once(int threads);

}  // namespace granudamp
