// Latency of the HTTP API on a large store: fills a fresh database with JOBS jobs (in
// sweeps of 10,000; cancelled, so the pool has nothing to run), serves it on a loopback
// port in this process and has CLIENTS keep-alive clients ask for random jobs, sweeps and
// job pages for SECONDS each. Prints requests/s and the median and 99th percentile
// latency of each request kind.
//
//   build/bench/api_bench [JOBS=100000] [CLIENTS=8] [SECONDS=5]
#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "results/store.hpp"
#include "server/api_server.hpp"

namespace {

using Clock = std::chrono::steady_clock;

struct Figures {
  double requests_per_s, p50_ms, p99_ms;
  int errors;
};

// `clients` threads each sending request(random) for `seconds`.
Figures measure(int port, int clients, double seconds,
                const std::function<std::string(std::mt19937_64&)>& path_of) {
  std::mutex mutex;
  std::vector<double> latencies_ms;
  std::atomic<int> errors{0};
  std::vector<std::thread> threads;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      httplib::Client http("127.0.0.1", port);
      http.set_keep_alive(true);
      http.set_tcp_nodelay(true);
      std::mt19937_64 random(static_cast<unsigned>(c + 1));
      std::vector<double> mine;
      while (Clock::now() < end) {
        const std::string path = path_of(random);
        const auto start = Clock::now();
        const httplib::Result r = http.Get(path.c_str());
        mine.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
        if (!r || r->status != 200) ++errors;
      }
      const std::lock_guard lock(mutex);
      latencies_ms.insert(latencies_ms.end(), mine.begin(), mine.end());
    });
  }
  for (std::thread& t : threads) t.join();
  std::sort(latencies_ms.begin(), latencies_ms.end());
  const auto at = [&](double q) {
    return latencies_ms[static_cast<std::size_t>(q * static_cast<double>(latencies_ms.size() - 1))];
  };
  return {static_cast<double>(latencies_ms.size()) / seconds, at(0.5), at(0.99), errors.load()};
}

}  // namespace

int main(int argc, char** argv) {
  const int jobs = argc > 1 ? std::atoi(argv[1]) : 100000;
  const int clients = argc > 2 ? std::atoi(argv[2]) : 8;
  const double seconds = argc > 3 ? std::atof(argv[3]) : 5.0;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("granudamp_api_bench_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string db = (dir / "bench.sqlite").string();

  const auto filling = Clock::now();
  int sweeps = 0;
  {
    granudamp::results::Store store(db);
    for (int first = 0; first < jobs; first += 10000, ++sweeps) {
      std::vector<granudamp::results::NewJob> batch;
      for (int j = first; j < std::min(jobs, first + 10000); ++j) {
        granudamp::results::NewJob job;
        job.identity = "bench-" + std::to_string(j);
        job.scene_json = R"({"kind": "damper", "excitation": {"frequency_Hz": )" +
                         std::to_string(80 + j % 236) + "}}";
        job.parameters = {{"excitation.frequency_Hz", 80 + j % 236}};
        batch.push_back(std::move(job));
      }
      const std::int64_t id =
          store.queue().create_sweep("bench-" + std::to_string(sweeps), "{}", batch);
      store.queue().cancel_sweep(id);
    }
  }
  std::printf("filled %s with %d jobs in %d sweeps in %.1f s\n", db.c_str(), jobs, sweeps,
              std::chrono::duration<double>(Clock::now() - filling).count());

  granudamp::server::ServeSettings settings;
  settings.db = db;
  settings.port = 0;
  granudamp::server::ApiServer server(settings);
  std::atomic<bool> stop{false};
  std::thread serving([&] { server.serve(stop); });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));

  const auto random_job = [jobs](std::mt19937_64& r) {
    return "/v1/jobs/" + std::to_string(1 + r() % static_cast<unsigned>(jobs));
  };
  const auto random_sweep = [sweeps](std::mt19937_64& r) {
    return "/v1/sweeps/" + std::to_string(1 + r() % static_cast<unsigned>(sweeps));
  };
  const auto job_page = [jobs](std::mt19937_64& r) {
    char token[32];
    std::snprintf(token, sizeof token, "n%llx",
                  static_cast<unsigned long long>(1 + r() % static_cast<unsigned>(jobs)));
    return std::string("/v1/jobs?page_size=100&page_token=") + token;
  };
  struct Kind {
    const char* name;
    std::function<std::string(std::mt19937_64&)> path;
  };
  for (const Kind& kind : {Kind{"GET /v1/jobs/{id}", random_job},
                           Kind{"GET /v1/sweeps/{id} (10,000 jobs each)", random_sweep},
                           Kind{"GET /v1/jobs?page_size=100", job_page}}) {
    for (const int n : {1, clients}) {
      const Figures f = measure(server.port(), n, seconds, kind.path);
      std::printf("%-40s %2d clients: %7.0f requests/s, p50 %6.2f ms, p99 %6.2f ms, %d errors\n",
                  kind.name, n, f.requests_per_s, f.p50_ms, f.p99_ms, f.errors);
    }
  }
  stop = true;
  serving.join();
  std::filesystem::remove_all(dir);
  return 0;
}
