// Latency of the HTTP API on a large store, in two modes.
//
// Queue routes: fills a fresh database with JOBS jobs (in sweeps of 10,000; cancelled, so
// the pool has nothing to run), serves it on a loopback port in this process and has
// CLIENTS keep-alive clients ask for random jobs, sweeps and job pages for SECONDS each.
// Prints requests/s and the median and 99th percentile latency of each request kind.
//
//   build/bench/api_bench [JOBS=100000] [CLIENTS=8] [SECONDS=5]
//
// Read path (`results`): one sweep of SIDE x SIDE jobs (granules.mass_kg x
// excitation.frequency_Hz over examples/scenes/quick.json, expanded by the sweeper as
// `granudamp sweep` does), every job finished with a whole engine result (result_to_json
// of a DamperResult, its numbers flattened into scalars as the job runner does), in a real
// store file; a real server on 127.0.0.1 answers GET /v1/results?sweep=1 (JSON and CSV)
// and GET /v1/sweeps/1/columns to one keep-alive client for SECONDS each (p50, p99);
// then `granudamp results --sweep 1 --format csv` runs as a child process and its peak
// RSS (getrusage of the child) and wall time are printed (docs/performance.md "The read
// path").
//
//   build/bench/api_bench results [SIDE=100] [SECONDS=10]
//   ($GRANUDAMP_BINARY: another build's binary; $API_BENCH_KEEP: keep the store file;
//   $API_BENCH_STORE: serve a kept store file instead of filling one)

// The engine's headers (Eigen) before httplib's: <resolv.h>, which httplib includes,
// defines _res, a parameter name in Eigen.
// clang-format off
#include "engine/io/result_json.hpp"
// clang-format on

#include <fcntl.h>
#include <httplib.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "results/store.hpp"
#include "server/api_server.hpp"
#include "sweeper/sweeps/sweep.hpp"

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

// A real server on a loopback port over `db`, in this process, for as long as it lives.
class ServedStore {
 public:
  explicit ServedStore(const std::string& db) : server_(settings_of(db)) {
    serving_ = std::thread([this] { server_.serve(stop_); });
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ~ServedStore() {
    stop_ = true;
    serving_.join();
  }
  int port() const { return server_.port(); }

 private:
  static granudamp::server::ServeSettings settings_of(const std::string& db) {
    granudamp::server::ServeSettings settings;
    settings.db = db;
    settings.port = 0;
    return settings;
  }
  granudamp::server::ApiServer server_;
  std::atomic<bool> stop_{false};
  std::thread serving_;
};

// Every number of a result as a scalar, by dotted name (what the job runner stores).
void flatten(const nlohmann::json& value, const std::string& name,
             std::vector<std::pair<std::string, double>>& out) {
  if (value.is_object()) {
    for (const auto& [key, member] : value.items()) {
      flatten(member, name.empty() ? key : name + "." + key, out);
    }
  } else if (value.is_number()) {
    out.emplace_back(name, value.get<double>());
  }
}

// The read path on one SIDE x SIDE sweep of finished jobs (the header's second mode).
int results_bench(int side, double seconds) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("granudamp_api_bench_" + std::to_string(getpid()));
  fs::create_directories(dir);
  // $API_BENCH_STORE: a store an earlier run kept (its sweep 1), instead of filling one.
  const char* kept = std::getenv("API_BENCH_STORE");
  const std::string db = kept != nullptr ? std::string(kept) : (dir / "bench.sqlite").string();
  const fs::path scene =
      fs::absolute(fs::path(GRANUDAMP_SOURCE_DIR) / "examples" / "scenes" / "quick.json");
  const fs::path description = dir / "sweep.json";
  {
    std::ofstream out(description);
    out << "{\"name\": \"read-path-bench\", \"scene\": \"" << scene.string()
        << "\", \"max_jobs\": " << side * side << ", \"axes\": ["
        << "{\"path\": \"granules.mass_kg\", \"start\": 0.1, \"stop\": 1.0, \"num\": " << side
        << "}, {\"path\": \"excitation.frequency_Hz\", \"start\": 170, \"stop\": 290, \"num\": "
        << side << "}]}\n";
  }
  const auto filling = Clock::now();
  std::int64_t sweep_id = 1;
  std::size_t jobs = 0;
  if (kept == nullptr) {
    namespace gr = granudamp::results;
    const granudamp::sweeper::Sweep sweep = granudamp::sweeper::load_sweep(description);
    std::vector<gr::NewJob> records;
    for (granudamp::sweeper::Job& job : granudamp::sweeper::expand(sweep))
      records.push_back(std::move(job.record));
    jobs = records.size();
    gr::Store store(db);
    sweep_id = store.queue().create_sweep(sweep.name, sweep.description_json, records);
    std::mt19937_64 random(1);
    std::uniform_real_distribution<double> spread(-1, 1);
    while (const std::optional<gr::JobRecord> job =
               store.queue().claim_job("bench", 3600, sweep_id)) {
      granudamp::DamperResult r;
      r.frequency_Hz = 230 + 60 * spread(random);
      r.excitation_amplitude_m = 1e-5 * (1 + 0.1 * spread(random));
      r.transmissibility_dB = 12 + 3 * spread(random);
      r.bare_transmissibility_dB = 19.8;
      r.damping_effect_dB = r.bare_transmissibility_dB - r.transmissibility_dB;
      r.granule_count = 200 + job->index % 50;
      r.granule_mass_kg = 0.1 + 0.9 * (1 + spread(random)) / 2;
      r.stats.steps = 100000 + job->index;
      r.stats.wall_time_s = 3 + spread(random);
      gr::JobOutput output;
      const nlohmann::json result = granudamp::io::result_to_json(r);
      output.result_json = result.dump();
      flatten(result, "", output.scalars);
      output.wall_time_s = r.stats.wall_time_s;
      store.queue().finish_job(job->job_id, "bench", output);
    }
  }
  if (kept == nullptr) {
    std::printf("filled %s with one sweep of %zu finished jobs in %.1f s\n", db.c_str(), jobs,
                std::chrono::duration<double>(Clock::now() - filling).count());
  }

  {
    const ServedStore server(db);
    const std::string id = std::to_string(sweep_id);
    struct Kind {
      std::string name, path;
    };
    for (const Kind& kind :
         {Kind{"GET /v1/results?sweep=ID", "/v1/results?sweep=" + id},
          Kind{"GET /v1/results?sweep=ID&format=csv", "/v1/results?format=csv&sweep=" + id},
          Kind{"GET /v1/sweeps/ID/columns?scalars=2", "/v1/sweeps/" + id +
                                                          "/columns?scalars=transmissibility_dB,"
                                                          "damping_effect_dB"}}) {
      const Figures f =
          measure(server.port(), 1, seconds, [&](std::mt19937_64&) { return kind.path; });
      std::printf(
          "%-40s 1 client: %5.0f requests in %.0f s, p50 %7.1f ms, p99 %7.1f ms, %d errors\n",
          kind.name.c_str(), f.requests_per_s * seconds, seconds, f.p50_ms, f.p99_ms, f.errors);
    }
  }

  // The CLI's export as its own process. Its peak RSS is read by a fresh, small process
  // (this program again, `peak-rss-of`) that starts it: a child forked from this one
  // starts with this process's memory, and Linux keeps that high-water mark across exec
  // (it read 148 MiB for an export of 27 MiB).
  // $GRANUDAMP_BINARY: another build's binary, to compare two builds on one store file.
  const char* binary = std::getenv("GRANUDAMP_BINARY");
  if (binary == nullptr) binary = GRANUDAMP_BINARY;
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  const std::string command = "'" + self + "' peak-rss-of '" + binary + "' results --db '" + db +
                              "' --sweep " + std::to_string(sweep_id) + " --format csv";
  const auto started = Clock::now();
  FILE* measuring = ::popen(command.c_str(), "r");
  long peak_kib = -1;
  if (measuring == nullptr || std::fscanf(measuring, "%ld", &peak_kib) != 1) peak_kib = -1;
  const int status = measuring ? ::pclose(measuring) : -1;
  std::printf("granudamp results --sweep ID --format csv: exit %d, %.2f s, peak RSS %.1f MiB\n",
              WIFEXITED(status) ? WEXITSTATUS(status) : -1,
              std::chrono::duration<double>(Clock::now() - started).count(),
              static_cast<double>(peak_kib) / 1024.0);
  if (std::getenv("API_BENCH_KEEP") != nullptr ||
      kept != nullptr) {  // to compare two builds' exports on it
    std::printf("kept %s\n", db.c_str());
  } else {
    fs::remove_all(dir);
  }
  return 0;
}

}  // namespace

// `api_bench peak-rss-of PROGRAM ARGS...`: runs PROGRAM (its output to /dev/null), prints
// its peak RSS in KiB and exits with its exit status.
int peak_rss_of(char** argv) {
  const pid_t child = fork();
  if (child == 0) {
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, STDOUT_FILENO);
    ::execv(argv[0], argv);
    std::_Exit(127);
  }
  int status = 0;
  rusage usage{};
  ::wait4(child, &status, 0, &usage);
  std::printf("%ld\n", usage.ru_maxrss);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
}

int main(int argc, char** argv) {
  if (argc > 2 && std::string(argv[1]) == "peak-rss-of") return peak_rss_of(argv + 2);
  if (argc > 1 && std::string(argv[1]) == "results") {
    return results_bench(argc > 2 ? std::atoi(argv[2]) : 100, argc > 3 ? std::atof(argv[3]) : 10.0);
  }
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

  auto server = std::make_unique<ServedStore>(db);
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
      const Figures f = measure(server->port(), n, seconds, kind.path);
      std::printf("%-40s %2d clients: %7.0f requests/s, p50 %6.2f ms, p99 %6.2f ms, %d errors\n",
                  kind.name, n, f.requests_per_s, f.p50_ms, f.p99_ms, f.errors);
    }
  }
  server.reset();
  std::filesystem::remove_all(dir);
  return 0;
}
