// The ceilings of the roofline in docs/performance.md ("A roofline for the contact
// kernel"), measured on the machine it runs on: what its cores can do at most, to set
// the force loop's flops and bytes against. Prints one line per measurement:
//   peak_fma threads=T gflop_s=X            fused multiply-adds on registers only
//   stream bytes=B threads=T gbyte_s=X      a[i] = b[i] + s c[i] over three arrays of B
//                                           bytes in all (read two, write one)
//   chase bytes=B ns_per_load=X             a dependent chain of loads, random over B bytes
// Each figure is the median of --repeats runs. The threads are std::threads, one per
// core asked for, not pinned: what a user's run gets without tuning.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <numeric>
#include <random>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Runs body(thread) on `threads` threads at once and returns the wall seconds.
template <class Body>
double timed_on_threads(int threads, Body body) {
  const Clock::time_point t0 = Clock::now();
  std::vector<std::thread> team;
  for (int t = 0; t < threads; ++t) team.emplace_back(body, t);
  for (std::thread& th : team) th.join();
  return seconds_since(t0);
}

// Eight doubles, the width of the engine's x86-64-v4 lanes (GCC splits it on narrower
// targets). Sixteen independent accumulators hide the multiply-add latency.
typedef double v8d __attribute__((vector_size(64)));
constexpr int kAccumulators = 16;

double fma_block(long iterations, double seed) {
  v8d acc[kAccumulators];
  for (int k = 0; k < kAccumulators; ++k) acc[k] = v8d{} + seed * (k + 1);
  const v8d a = v8d{} + 0.999999, b = v8d{} + 1e-7;
  for (long n = 0; n < iterations; ++n) {
    for (int k = 0; k < kAccumulators; ++k) acc[k] = acc[k] * a + b;
  }
  double sum = 0;
  for (int k = 0; k < kAccumulators; ++k) {
    for (int l = 0; l < 8; ++l) sum += acc[k][l];
  }
  return sum;
}

double peak_fma_gflop_s(int threads, long iterations) {
  std::vector<double> sink(threads);
  const double s =
      timed_on_threads(threads, [&](int t) { sink[t] = fma_block(iterations, t + 1); });
  if (std::accumulate(sink.begin(), sink.end(), 0.0) == 42.0) std::puts("");  // keep the work
  return 2.0 * 8 * kAccumulators * static_cast<double>(iterations) * threads / s / 1e9;
}

double stream_gbyte_s(std::size_t bytes, int threads, int passes) {
  const std::size_t n = bytes / (3 * sizeof(double)) / threads;
  std::vector<std::vector<double>> a(threads), b(threads), c(threads);
  for (int t = 0; t < threads; ++t) {
    a[t].assign(n, 0.0);
    b[t].assign(n, 1.0);
    c[t].assign(n, 2.0);
  }
  const double s = timed_on_threads(threads, [&](int t) {
    double* x = a[t].data();
    const double *y = b[t].data(), *z = c[t].data();
    for (int p = 0; p < passes; ++p) {
      for (std::size_t i = 0; i < n; ++i) x[i] = y[i] + 0.5 * z[i];
    }
  });
  return 3.0 * sizeof(double) * static_cast<double>(n) * passes * threads / s / 1e9;
}

double chase_ns_per_load(std::size_t bytes, long loads) {
  const std::size_t n = bytes / sizeof(std::size_t);
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::shuffle(order.begin() + 1, order.end(), std::mt19937_64(1));
  std::vector<std::size_t> next(n);
  for (std::size_t i = 0; i < n; ++i) next[order[i]] = order[(i + 1) % n];
  std::size_t at = 0;
  const Clock::time_point t0 = Clock::now();
  for (long k = 0; k < loads; ++k) at = next[at];
  const double s = seconds_since(t0);
  if (at == n) std::puts("");  // keep the chain
  return s / static_cast<double>(loads) * 1e9;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"The machine's ceilings for the roofline of the contact kernel"};
  int max_threads = 2, repeats = 3;
  app.add_option("--threads", max_threads, "Measure on 1 .. this many threads")
      ->check(CLI::Range(1, 256));
  app.add_option("--repeats", repeats, "Runs of each measurement; the median is printed")
      ->check(CLI::Range(1, 100));
  CLI11_PARSE(app, argc, argv);

  for (int t = 1; t <= max_threads; ++t) {
    std::vector<double> g;
    for (int r = 0; r < repeats; ++r) g.push_back(peak_fma_gflop_s(t, 20'000'000));
    std::printf("peak_fma threads=%d gflop_s=%.1f\n", t, median(g));
  }
  // 192 KiB: within L2; 12 MiB: beyond L2, within a CCD's L3; 768 MiB: main memory.
  for (const std::size_t bytes :
       {std::size_t{192} << 10, std::size_t{12} << 20, std::size_t{768} << 20}) {
    const int passes = static_cast<int>(std::max<std::size_t>(1, (std::size_t{6} << 30) / bytes));
    for (int t = 1; t <= max_threads; ++t) {
      std::vector<double> g;
      for (int r = 0; r < repeats; ++r) g.push_back(stream_gbyte_s(bytes, t, passes));
      std::printf("stream bytes=%zu threads=%d gbyte_s=%.1f\n", bytes, t, median(g));
    }
  }
  for (const std::size_t bytes : {std::size_t{32} << 10, std::size_t{512} << 10,
                                  std::size_t{8} << 20, std::size_t{256} << 20}) {
    std::vector<double> g;
    for (int r = 0; r < repeats; ++r) g.push_back(chase_ns_per_load(bytes, 20'000'000));
    std::printf("chase bytes=%zu ns_per_load=%.2f\n", bytes, median(g));
  }
  return 0;
}
