#include "api_client.hpp"

#include <httplib.h>

#include <stdexcept>

#include "engine/error.hpp"

namespace granudamp::cli {

struct ApiClient::Impl {
  Impl(const std::string& server_url, const std::string& bearer)
      : url(server_url), client(server_url) {
    client.set_keep_alive(true);
    client.set_tcp_nodelay(true);
    client.set_connection_timeout(10, 0);
    client.set_read_timeout(120, 0);
    if (!bearer.empty()) client.set_bearer_token_auth(bearer.c_str());
  }
  Answer answer(const httplib::Result& result, const std::string& what) {
    if (!result) {
      throw std::runtime_error("no answer from " + url + " to " + what + ": " +
                               httplib::to_string(result.error()));
    }
    return {result->status, result->body};
  }
  std::string url;
  httplib::Client client;
};

ApiClient::ApiClient(const std::string& url, const std::string& token)
    : impl_(std::make_unique<Impl>(url, token)) {
  if (!impl_->client.is_valid()) {
    throw granudamp::Error(ErrorKind::refused, "", "--server " + url + " is not a server address",
                           "http://HOST:PORT");
  }
}

ApiClient::~ApiClient() = default;

ApiClient::Answer ApiClient::get(const std::string& path) {
  return impl_->answer(impl_->client.Get(path.c_str()), "GET " + path);
}

ApiClient::Answer ApiClient::post(const std::string& path, const std::string& json_body) {
  return impl_->answer(impl_->client.Post(path.c_str(), json_body, "application/json"),
                       "POST " + path);
}

}  // namespace granudamp::cli
