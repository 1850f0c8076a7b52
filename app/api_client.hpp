#pragma once
// A minimal client of granudamp's HTTP API for the command line (sweep --server): keeps
// cpp-httplib out of the other command files.
#include <memory>
#include <string>

namespace granudamp::cli {

class ApiClient {
 public:
  // `url`: "http://HOST:PORT"; `token` ("" for none) is sent as a bearer token.
  ApiClient(const std::string& url, const std::string& token);
  ~ApiClient();
  ApiClient(const ApiClient&) = delete;
  ApiClient& operator=(const ApiClient&) = delete;

  struct Answer {
    int status = 0;
    std::string body;
  };
  // Throws std::runtime_error naming the server when there is no answer at all.
  Answer get(const std::string& path);
  Answer post(const std::string& path, const std::string& json_body);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace granudamp::cli
