#pragma once
// A real `granudamp serve --port 0` child process and the answers of cpp-httplib's client
// to it, for the tests that talk to the server over loopback.
#include <arpa/inet.h>
#include <httplib.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "process.hpp"
#include "stall_guard.hpp"

namespace granudamp::testing {

// A running `granudamp serve --port 0`; the port is read from its first line of output.
class Server {
 public:
  Server(const std::filesystem::path& dir, const std::string& db,
         std::vector<std::string> extra = {}, int workers = 1) {
    std::vector<std::string> args = {
        "serve", "--db", db, "--port", "0", "--workers", std::to_string(workers)};
    args.insert(args.end(), extra.begin(), extra.end());
    out_ = dir / "serve.out";
    err_ = dir / "serve.err";
    process_ = std::make_unique<Process>(args, out_, err_);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (std::chrono::steady_clock::now() < deadline && port_ == 0) {
      std::ifstream in(out_);
      std::string line;
      if (std::getline(in, line)) {
        const std::size_t colon = line.rfind(':', line.find(" ("));
        if (line.find("://127.0.0.1:") != std::string::npos && colon != std::string::npos) {
          port_ = std::atoi(line.c_str() + colon + 1);
        }
      }
      if (port_ == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  int port() const { return port_; }
  Process& process() { return *process_; }
  std::string errors() const {
    std::ifstream in(err_);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
  }
  std::unique_ptr<httplib::Client> client() const {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", port_);
    c->set_read_timeout(60, 0);
    c->set_connection_timeout(5, 0);
    c->set_tcp_nodelay(true);
    return c;
  }

 private:
  std::filesystem::path out_, err_;
  std::unique_ptr<Process> process_;
  int port_ = 0;
};

struct Answer {
  int status = 0;  // 0: no answer (transport error)
  std::string body, content_type, location;
  httplib::Headers headers;
  nlohmann::json doc() const { return nlohmann::json::parse(body); }
};

inline Answer answer_of(const httplib::Result& r) {
  Answer a;
  if (!r) return a;
  a.status = r->status;
  a.body = r->body;
  a.content_type = r->get_header_value("Content-Type");
  a.location = r->get_header_value("Location");
  a.headers = r->headers;
  return a;
}

// A blocking TCP connection to 127.0.0.1:`port` whose reads give up after `timeout_s`
// (by default a stall guard of 10 s, ten times as long under the address sanitizer:
// tests/stall_guard.hpp); -1 if it cannot connect.
inline int connect_to(int port, int timeout_s = 10 * kStallGuardScale) {
  const int sock = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(sock, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
    ::close(sock);
    return -1;
  }
  timeval timeout{timeout_s, 0};
  setsockopt(sock, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  return sock;
}

// Everything the peer sends until it closes (or the read timeout), "" if nothing.
inline std::string read_all(int sock) {
  std::string answer;
  char buffer[4096];
  for (ssize_t n; (n = ::recv(sock, buffer, sizeof buffer, 0)) > 0;) {
    answer.append(buffer, static_cast<std::size_t>(n));
  }
  return answer;
}

// Sends `request` as it is on a new connection and returns the whole answer.
inline std::string raw_exchange(int port, const std::string& request) {
  const int sock = connect_to(port);
  if (sock < 0) return "";
  for (std::size_t sent = 0; sent < request.size();) {
    const ssize_t n = ::send(sock, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<std::size_t>(n);
  }
  std::string answer = read_all(sock);
  ::close(sock);
  return answer;
}

inline int status_of(const std::string& answer) {
  return answer.size() > 12 ? std::atoi(answer.c_str() + 9) : 0;
}

}  // namespace granudamp::testing
