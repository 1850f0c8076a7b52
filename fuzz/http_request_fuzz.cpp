// The HTTP request path without sockets (server/api_server.hpp ApiServer::answer): any
// bytes get an answer (or none, for bytes that are not a request) and no crash; an
// answer is an HTTP/1.1 status line, and every error answer is a problem document.
// The server runs on a fresh store in a temporary directory, with a token, so that the
// fuzzer explores the unauthorised path and, with the token in the seeds, the routes.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "fuzz/fuzz_support.hpp"
#include "server/api_server.hpp"

namespace {

std::filesystem::path store_dir;

void remove_store_dir() {
  std::error_code ignored;
  std::filesystem::remove_all(store_dir, ignored);
}

granudamp::server::ApiServer& server() {
  static const std::unique_ptr<granudamp::server::ApiServer> api = [] {
    store_dir = std::filesystem::temp_directory_path() /
                ("granudamp-fuzz-http-" + std::to_string(::getpid()));
    std::filesystem::create_directories(store_dir);
    std::atexit(remove_store_dir);
    granudamp::server::ServeSettings settings;
    settings.db = (store_dir / "fuzz.sqlite").string();
    settings.port = 0;
    settings.token = "fuzz-token-0123456789";
    settings.max_jobs_per_request = 16;
    return std::make_unique<granudamp::server::ApiServer>(settings);
  }();
  return *api;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string answer = server().answer(granudamp::fuzz::text_of(data, size));
  if (answer.empty()) return 0;
  if (answer.rfind("HTTP/1.1 ", 0) != 0) __builtin_trap();
  const int status = std::atoi(answer.c_str() + 9);
  if (status < 100 || status > 599) __builtin_trap();
  if (status >= 400 && answer.find("application/problem+json") == std::string::npos) {
    __builtin_trap();
  }
  return 0;
}
