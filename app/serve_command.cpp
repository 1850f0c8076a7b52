// granudamp serve [--db FILE] [--host 127.0.0.1] [--port 8080] [--workers N]
//                 [--threads-per-job N] [--token TOKEN | --token-file FILE]
//                 [--tls-cert PEM --tls-key PEM] [--checkpoint-interval-s S]
//                 [--scheduler local|slurm ...]
//
// The HTTP API (docs/api.md) over the store, with a worker pool running what is queued.
// Prints the address it serves on stdout (one line, "granudamp: serving http://HOST:PORT"),
// so that scripts and tests that ask for --port 0 learn the port. SIGINT/SIGTERM: stop
// accepting requests, release running jobs to the queue, exit 0; a restart resumes them.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>

#include "cancel_on_signal.hpp"
#include "commands.hpp"
#include "scheduler_options.hpp"
#include "server/api_server.hpp"

namespace granudamp::cli {
namespace {

// The token in `file`: its first line, without the line end and surrounding blanks.
std::string read_token_file(const std::string& file) {
  std::ifstream in(file);
  std::string token;
  if (!in) {
    throw BadInput("--token-file " + file + ": cannot be read",
                   "a file whose first line is the token");
  }
  std::getline(in, token);
  const std::size_t first = token.find_first_not_of(" \t\r");
  const std::size_t last = token.find_last_not_of(" \t\r");
  token = first == std::string::npos ? "" : token.substr(first, last - first + 1);
  if (token.empty()) {
    throw BadInput("--token-file " + file + ": the first line is empty", "the token");
  }
  return token;
}

int serve(server::ServeSettings settings, const std::string& token_file,
          const SchedulerOptions& scheduler) {
  if (scheduler.slurm_chosen()) settings.scheduler = make_scheduler(scheduler);
  if (!token_file.empty()) {
    settings.token = read_token_file(token_file);
  } else if (settings.token.empty()) {
    if (const char* env = std::getenv("GRANUDAMP_TOKEN"); env != nullptr) settings.token = env;
  }
  std::unique_ptr<server::ApiServer> api;
  try {
    api = std::make_unique<server::ApiServer>(settings);
  } catch (const Error& e) {
    throw BadInput(e);
  }
  const CancelOnSignal signals;
  std::printf("granudamp: serving %s://%s:%d (database %s, %d workers)\n",
              settings.tls_certificate_file.empty() ? "http" : "https", settings.host.c_str(),
              api->port(), settings.db.c_str(), settings.workers);
  std::fflush(stdout);
  api->serve(*signals.flag());
  const int signal = CancelOnSignal::signal_received();
  std::fprintf(stderr, "granudamp: serve stopped%s; running jobs went back to the queue\n",
               signal != 0 ? " on a signal" : "");
  return kExitOk;
}

}  // namespace

void add_serve_command(CLI::App& app, Action& action) {
  auto settings = std::make_shared<server::ServeSettings>();
  auto scheduler = std::make_shared<SchedulerOptions>();
  settings->db.clear();
  settings->workers = 0;
  CLI::App* serve_app =
      app.add_subcommand("serve", "Serve the HTTP API (docs/api.md) and run what is submitted");
  serve_app->add_option("--db", settings->db,
                        "Results database (default: $GRANUDAMP_DB, else granudamp.sqlite)");
  serve_app->add_option("--host", settings->host, "Address to listen on")->capture_default_str();
  serve_app->add_option("--port", settings->port, "Port (0: any free port, printed on start)")
      ->capture_default_str()
      ->check(CLI::Range(0, 65535));
  serve_app
      ->add_option("--workers", settings->workers,
                   "Jobs run at once (default: the cores divided by --threads-per-job)")
      ->check(CLI::Range(1, 1 << 12));
  serve_app
      ->add_option("--threads-per-job", settings->threads_per_job, "Engine threads of each job")
      ->check(CLI::Range(1, 1 << 12));
  auto token_file = std::make_shared<std::string>();
  CLI::Option* token =
      serve_app->add_option("--token", settings->token,
                            "Bearer token every request but GET /v1/health must carry (default: "
                            "$GRANUDAMP_TOKEN); required off loopback, 16 characters or more. "
                            "Visible to other users in ps: prefer --token-file");
  serve_app
      ->add_option("--token-file", *token_file,
                   "File whose first line is the token (instead of --token)")
      ->excludes(token);
  serve_app->add_option("--tls-cert", settings->tls_certificate_file,
                        "PEM certificate chain: serve HTTPS (with --tls-key)");
  serve_app->add_option("--tls-key", settings->tls_key_file, "PEM private key of --tls-cert");
  add_checkpoint_interval_option(*serve_app, settings->checkpoint_interval_s);
  add_scheduler_options(*serve_app, *scheduler);
  serve_app->add_option("--http-threads", settings->http_threads, "Connections served at once")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  serve_app
      ->add_option("--max-connections", settings->max_connections,
                   "Connections served and waiting; more are answered 503")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  serve_app
      ->add_option("--request-timeout", settings->request_timeout_s,
                   "Seconds for a request's head and body to arrive")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 3600.0));
  serve_app
      ->add_option("--max-jobs-per-request", settings->max_jobs_per_request,
                   "Most jobs one POST may queue; larger sweeps are answered 413")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  serve_app->callback([settings, token_file, scheduler, &action] {
    if (settings->db.empty()) settings->db = default_database();
    if (scheduler->slurm_chosen() && settings->workers == 0) {
      settings->workers = kDefaultSlurmTasksAtOnce;
    }
    if (settings->workers == 0) {
      const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
      settings->workers = std::max(1, cores / settings->threads_per_job);
    }
    action = [settings, token_file, scheduler] {
      return serve(*settings, *token_file, *scheduler);
    };
  });
}

}  // namespace granudamp::cli
