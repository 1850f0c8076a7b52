#pragma once
// How long a request's body is, read from its head as RFC 9112 section 6.3 says, before
// cpp-httplib parses it (internal to server/). cpp-httplib 0.11 takes the first of two
// differing Content-Length headers, uses Content-Length beside a Transfer-Encoding it
// does not know, reads no body of a GET, skips header lines it cannot parse and leaves
// the body of a request it refuses unread: each time, bytes the client sent inside one
// request would be parsed as the next one. GuardedServer (guarded_server.cpp) checks
// every head here first and closes the connection after any request whose length is
// ambiguous, refused or not wholly read.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace granudamp::server {

// What the head says of the body that follows it.
struct Framing {
  std::string method;                           // "GET", "POST", ...
  std::optional<std::uint64_t> content_length;  // Content-Length, when given
  bool chunked = false;                         // Transfer-Encoding: chunked
  // Header names the client sent with an empty value: cpp-httplib drops such a header,
  // so a handler could not tell "Idempotency-Key:" from no key at all.
  std::vector<std::string> empty_headers;
};

// Why a head is refused: 400 (the length is ambiguous or the head malformed) or 501 (a
// method or transfer coding this server does not implement); detail says what was wrong
// and what is accepted.
struct FramingRefusal {
  int status = 400;
  std::string detail;
};

// The request line alone (without its CRLF): a method outside HTTP's is refused, 501, as
// soon as its line has arrived (cpp-httplib would refuse it 400 without reading the rest
// of the head, which would then be parsed as the next request).
std::optional<FramingRefusal> check_request_line(std::string_view line);

// The head's request line and headers, each line ending in CRLF, the empty line included.
// Returns the refusal, or nullopt and fills `framing`. Linear in the head's length.
std::optional<FramingRefusal> check_framing(std::string_view head, Framing& framing);

}  // namespace granudamp::server
