#include "engine/io/json_text.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include "engine/error.hpp"

namespace granudamp::io {
namespace {

// Follows nlohmann's parse events, so that a refusal names the element being read:
// a repeated key, nesting past kMaxJsonDepth, or (on a parse error) the value that broke.
template <class BasicJson>
class ReadingPosition {
 public:
  using Event = typename BasicJson::parse_event_t;

  // The parser callback; false is never returned (every element is kept).
  bool operator()(int depth, Event event, const BasicJson& parsed) {
    switch (event) {
      case Event::object_start:
      case Event::array_start:
        begin_element();
        frames_.push_back({event == Event::array_start, {}, {}, 0});
        if (depth >= kMaxJsonDepth) {
          throw Error(ErrorKind::refused, pointer(),
                      "nests deeper than " + std::to_string(kMaxJsonDepth) + " arrays and objects",
                      "at most " + std::to_string(kMaxJsonDepth) + " levels");
        }
        break;
      case Event::object_end:
      case Event::array_end:
        frames_.pop_back();
        break;
      case Event::key: {
        Frame& frame = frames_.back();
        frame.token = parsed.template get<std::string>();
        if (!frame.keys.insert(frame.token).second) {
          throw Error(ErrorKind::refused, pointer(), "repeats a key of its object",
                      "each key once");
        }
        break;
      }
      case Event::value:
        begin_element();
        break;
    }
    return true;
  }

  // The element being read: after an error, the one that broke (in an array, the entry
  // after the last complete one).
  std::string pointer_of_next() const { return pointer(/*next=*/true); }

 private:
  struct Frame {
    bool is_array;
    std::set<std::string> keys;
    std::string token;  // the last key read, unescaped
    std::size_t next_index;
  };
  void begin_element() {
    if (!frames_.empty() && frames_.back().is_array) ++frames_.back().next_index;
  }
  // The innermost frame is the container being read: it adds a token only once it holds
  // something (a key read; with `next`, the array entry after the last one begun).
  std::string pointer(bool next = false) const {
    nlohmann::json::json_pointer at;
    for (std::size_t i = 0; i < frames_.size(); ++i) {
      const Frame& f = frames_[i];
      const bool innermost = i + 1 == frames_.size();
      if (f.is_array) {
        if (!innermost) {
          at /= f.next_index - 1;
        } else if (next) {
          at /= f.next_index;
        }
      } else if (!f.keys.empty()) {
        at /= f.token;
      }
    }
    return at.to_string();
  }
  std::vector<Frame> frames_;
};

// "at line L, column C" of the byte `byte` (nlohmann counts the offending one).
std::string position_words(std::string_view text, std::size_t byte) {
  const std::size_t at = std::min(byte == 0 ? 0 : byte - 1, text.size());
  const std::string_view before = text.substr(0, at);
  const std::size_t line =
      1 + static_cast<std::size_t>(std::count(before.begin(), before.end(), '\n'));
  const std::size_t line_start =
      before.rfind('\n') == std::string_view::npos ? 0 : before.rfind('\n') + 1;
  return "at line " + std::to_string(line) + ", column " + std::to_string(at - line_start + 1);
}

template <class BasicJson>
BasicJson read(std::string_view text, std::string_view origin) {
  ReadingPosition<BasicJson> position;
  try {
    return BasicJson::parse(
        text, [&position](int depth, typename BasicJson::parse_event_t event, BasicJson& parsed) {
          return position(depth, event, parsed);
        });
  } catch (const nlohmann::json::parse_error& e) {
    std::string detail = e.what();
    if (const auto column = detail.find("column"); column != std::string::npos) {
      if (const auto colon = detail.find(": ", column); colon != std::string::npos) {
        detail = detail.substr(colon + 2);
      }
    }
    throw Error(ErrorKind::refused, "",
                "malformed JSON in " + std::string(origin) + " " + position_words(text, e.byte) +
                    ": " + detail,
                "a JSON document, RFC 8259");
  } catch (const nlohmann::json::out_of_range&) {
    // The parser's one range error: a number whose magnitude a double cannot hold.
    throw Error(ErrorKind::refused, position.pointer_of_next(),
                "is a number beyond the range of a double", "a magnitude below 1.8e308");
  }
}

[[noreturn]] void refuse_range(const nlohmann::json& value, const std::string& pointer,
                               const std::string& lowest, const std::string& highest) {
  throw Error(
      ErrorKind::refused, pointer,
      "is " + echoed_json(value) + ", which is not an integer from " + lowest + " to " + highest,
      "an integer from " + lowest + " to " + highest);
}

}  // namespace

std::string echoed_json(const nlohmann::json& value) {
  return echoed(value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

std::string value_words(const nlohmann::json& value) {
  if (value.is_object()) return "an object";
  if (value.is_array()) return "an array";
  if (value.is_boolean()) return value.dump() + " (a boolean)";
  return echoed_json(value);
}

nlohmann::json read_json(std::string_view text, std::string_view origin) {
  return read<nlohmann::json>(text, origin);
}

nlohmann::ordered_json read_ordered_json(std::string_view text, std::string_view origin) {
  return read<nlohmann::ordered_json>(text, origin);
}

std::int64_t checked_integer(const nlohmann::json& value, const std::string& pointer,
                             std::int64_t lowest, std::int64_t highest) {
  const auto refuse = [&]() -> std::int64_t {
    refuse_range(value, pointer, std::to_string(lowest), std::to_string(highest));
  };
  if (value.is_number_unsigned()) {
    const std::uint64_t u = value.get<std::uint64_t>();
    if (highest < 0 || u > static_cast<std::uint64_t>(highest)) return refuse();
    return static_cast<std::int64_t>(u);
  }
  if (value.is_number_integer()) {
    const std::int64_t i = value.get<std::int64_t>();
    return i < lowest || i > highest ? refuse() : i;
  }
  if (!value.is_number_float()) return refuse();
  // In doubles: every int64 bound is within a double's range, and a value that compares
  // inside them converts exactly (it is integral and below 2^63 in magnitude).
  const double d = value.get<double>();
  if (!std::isfinite(d) || d != std::trunc(d) || d < static_cast<double>(lowest) ||
      d > static_cast<double>(highest) || d >= 9.2233720368547758e18) {
    return refuse();
  }
  const auto i = static_cast<std::int64_t>(d);
  return i < lowest || i > highest ? refuse() : i;
}

std::uint64_t checked_unsigned(const nlohmann::json& value, const std::string& pointer,
                               std::uint64_t highest) {
  const auto refuse = [&]() -> std::uint64_t {
    refuse_range(value, pointer, "0", std::to_string(highest));
  };
  if (value.is_number_unsigned()) {
    const std::uint64_t u = value.get<std::uint64_t>();
    return u > highest ? refuse() : u;
  }
  if (value.is_number_integer()) {
    const std::int64_t i = value.get<std::int64_t>();
    return i < 0 || static_cast<std::uint64_t>(i) > highest ? refuse()
                                                            : static_cast<std::uint64_t>(i);
  }
  if (!value.is_number_float()) return refuse();
  const double d = value.get<double>();
  // 2^64 is the first double past every uint64.
  if (!std::isfinite(d) || d != std::trunc(d) || d < 0 || d >= 1.8446744073709552e19) {
    return refuse();
  }
  const auto u = static_cast<std::uint64_t>(d);
  return u > highest ? refuse() : u;
}

}  // namespace granudamp::io
