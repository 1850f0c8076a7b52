#include "server/request_framing.hpp"

#include <algorithm>
#include <array>
#include <cctype>

namespace granudamp::server {
namespace {

// The methods cpp-httplib's parser knows, and of those the ones whose body it reads
// (detail::expect_content): a body on any other method would be read as the next request.
constexpr std::array<std::string_view, 10> kKnownMethods = {
    "GET", "HEAD", "POST", "PUT", "DELETE", "CONNECT", "OPTIONS", "TRACE", "PATCH", "PRI"};
constexpr std::array<std::string_view, 5> kBodyMethods = {"POST", "PUT", "PATCH", "DELETE", "PRI"};
// 19 digits always fit a std::uint64_t.
constexpr std::size_t kMaxLengthDigits = 19;

bool same_name(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

bool is_blank(char c) {
  return c == ' ' || c == '\t';
}

std::string_view trimmed(std::string_view text) {
  while (!text.empty() && is_blank(text.front())) text.remove_prefix(1);
  while (!text.empty() && is_blank(text.back())) text.remove_suffix(1);
  return text;
}

template <std::size_t N>
bool one_of(const std::array<std::string_view, N>& set, std::string_view word) {
  return std::find(set.begin(), set.end(), word) != set.end();
}

FramingRefusal ambiguous(std::string what) {
  return {400, std::move(what) +
                   "; a request whose length is ambiguous is refused and its connection closed "
                   "(accepted: one Content-Length of decimal digits, or Transfer-Encoding: "
                   "chunked alone, on a POST)"};
}

}  // namespace

std::optional<FramingRefusal> check_request_line(std::string_view line) {
  // An empty or malformed request line is cpp-httplib's to refuse (400), and the
  // connection closes after it: what follows it was never parsed.
  const std::string_view method = line.substr(0, line.find(' '));
  if (method.empty() || one_of(kKnownMethods, method)) return std::nullopt;
  return FramingRefusal{501, "the method " + std::string(method.substr(0, 32)) +
                                 " is not implemented (accepted: GET, POST)"};
}

std::optional<FramingRefusal> check_framing(std::string_view head, Framing& framing) {
  framing = Framing{};
  const std::size_t line_end = head.find("\r\n");
  const std::string_view request_line = head.substr(0, line_end);
  framing.method = std::string(request_line.substr(0, request_line.find(' ')));
  if (std::optional<FramingRefusal> refusal = check_request_line(request_line)) return refusal;
  std::optional<std::string_view> length_text, coding;
  int codings = 0;
  for (std::size_t at = line_end == std::string_view::npos ? head.size() : line_end + 2;
       at < head.size();) {
    const std::size_t end = std::min(head.find("\r\n", at), head.size());
    const std::string_view line = head.substr(at, end - at);
    at = end + 2;
    if (line.empty()) break;  // the end of the head
    if (is_blank(line.front())) {
      return ambiguous("a header line continues the one before it (obs-fold, RFC 9112 5.2)");
    }
    const std::size_t colon = line.find(':');
    if (colon == std::string_view::npos || colon == 0) {
      return ambiguous("a header line has no name and colon: '" + std::string(line.substr(0, 64)) +
                       "'");
    }
    const std::string_view name = line.substr(0, colon);
    if (std::any_of(name.begin(), name.end(), is_blank)) {
      return ambiguous("the header name '" + std::string(name.substr(0, 64)) +
                       "' has white space before its colon (RFC 9112 5.1)");
    }
    const std::string_view value = trimmed(line.substr(colon + 1));
    if (value.empty()) framing.empty_headers.emplace_back(name);
    if (same_name(name, "Content-Length")) {
      if (value.empty() || value.size() > kMaxLengthDigits ||
          !std::all_of(value.begin(), value.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        return ambiguous("Content-Length '" + std::string(value.substr(0, 32)) +
                         "' is not a decimal number of bytes");
      }
      if (length_text && *length_text != value) {
        return ambiguous("two Content-Length headers disagree (" + std::string(*length_text) +
                         " and " + std::string(value) + ")");
      }
      length_text = value;
    } else if (same_name(name, "Transfer-Encoding")) {
      ++codings;
      coding = value;
    }
  }
  if (coding && length_text) {
    return ambiguous("Transfer-Encoding and Content-Length are both given (RFC 9112 6.3)");
  }
  if (coding && (codings > 1 || !same_name(*coding, "chunked"))) {
    return FramingRefusal{501, "the transfer coding '" + std::string(coding->substr(0, 64)) +
                                   "' is not implemented (accepted: Transfer-Encoding: chunked "
                                   "alone, or Content-Length)"};
  }
  if (length_text) framing.content_length = std::stoull(std::string(*length_text));
  framing.chunked = coding.has_value();
  const bool has_body = framing.chunked || framing.content_length.value_or(0) > 0;
  if (has_body && !one_of(kBodyMethods, framing.method)) {
    return ambiguous("a " + framing.method +
                     " request carries a body, which this server "
                     "does not read (it would be taken for the next request)");
  }
  return std::nullopt;
}

}  // namespace granudamp::server
