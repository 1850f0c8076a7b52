#pragma once
// The project's one error type, used by the engine, the sweeper, the server and the CLI.
// An error is data: a kind (what the caller may do about it) and one or more fields, each
// saying where (the JSON pointer of the offending input, e.g. "/granules/mass_kg", or ""
// for the whole input or a simulation), what is wrong and what would be accepted. Layers
// add context by making a new Error from an old one's fields, never by parsing what() back;
// what() is the text rendering a person reads (render_fields).
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace granudamp {

enum class ErrorKind {
  refused,           // well-formed input that cannot run (HTTP 422; CLI exit 2)
  invalid_document,  // malformed JSON or a document off its schema (HTTP 400)
  unknown_path,      // an override or swept path that names no field of the scene (HTTP 422)
  too_many_jobs,     // a sweep over its job limit (HTTP 413)
  // Not the input's fault: a run that failed (a blow-up, a granule out of the link) or a
  // file that could not be written or an installed file that is unusable (HTTP 500; CLI
  // exit 1). The other kinds are the input's (CLI exit 2).
  failed,
};

// What a message may echo of a client's or a user's text (a value, a path, a name, a
// --set assignment): its first kMaxEchoedChars code points, so that an error about a
// value of a megabyte is a line, not a megabyte (it goes into HTTP answers and logs).
// Paths of the scene are far shorter. A pointer rendered in front of a message is cut at
// kMaxEchoedPointerChars; the pointer an Error carries as data is kept whole.
inline constexpr std::size_t kMaxEchoedChars = 100;
inline constexpr std::size_t kMaxEchoedPointerChars = 256;

// `text` whole if it has at most `max_chars` code points (UTF-8), else its first
// `max_chars` and "... (N bytes)", N the whole text's size. Every message that repeats
// what was sent passes it through here.
inline std::string echoed(std::string_view text, std::size_t max_chars = kMaxEchoedChars) {
  std::size_t chars = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const bool starts_code_point = (static_cast<unsigned char>(text[i]) & 0xC0u) != 0x80u;
    if (starts_code_point && chars++ == max_chars) {
      return std::string(text.substr(0, i)) + "... (" + std::to_string(text.size()) + " bytes)";
    }
  }
  return std::string(text);
}

struct ErrorField {
  std::string pointer;   // "" for the whole input or a simulation fault
  std::string message;   // what is wrong, without the pointer in front
  std::string accepted;  // what would be; "" when the message says it or nothing would
};

// "pointer: message (accepted: ...)" per field, the first on the first line and each
// further one on its own ("(top level)" for an empty pointer there). A pointer longer than
// kMaxEchoedPointerChars is cut (echoed).
inline std::string render_fields(const std::vector<ErrorField>& fields, bool with_first_pointer) {
  std::string text;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const ErrorField& f = fields[i];
    const std::string pointer = echoed(f.pointer, kMaxEchoedPointerChars);
    if (i > 0) text += "\n" + (f.pointer.empty() ? std::string("(top level)") : pointer) + ": ";
    if (i == 0 && with_first_pointer && !f.pointer.empty()) text += pointer + ": ";
    text += f.message;
    if (!f.accepted.empty()) text += " (accepted: " + f.accepted + ")";
  }
  return text;
}

class Error : public std::runtime_error {
 public:
  Error(std::string pointer, const std::string& message)
      : Error(ErrorKind::refused, {{std::move(pointer), message, ""}}) {}
  Error(ErrorKind kind, std::string pointer, const std::string& message, std::string accepted = "")
      : Error(kind, {{std::move(pointer), message, std::move(accepted)}}) {}
  Error(ErrorKind kind, std::vector<ErrorField> fields)
      : Error(kind, at_least_one(std::move(fields)), 0) {}

  ErrorKind kind() const { return kind_; }
  const std::vector<ErrorField>& fields() const { return fields_; }
  // The first field's pointer.
  const std::string& pointer() const { return fields_.front().pointer; }
  // What is wrong, without the first pointer in front (every field rendered).
  const std::string& message() const { return message_; }
  // The same error seen from an outer document: `prefix` before every pointer (e.g. a
  // scene's "/granules/mass_kg" as "/scene/granules/mass_kg" in a sweep description).
  Error within(const std::string& prefix) const {
    std::vector<ErrorField> fields = fields_;
    for (ErrorField& f : fields) f.pointer = prefix + f.pointer;
    return Error(kind_, std::move(fields));
  }

 private:
  Error(ErrorKind kind, std::vector<ErrorField>&& fields, int)
      : std::runtime_error(render_fields(fields, true)),
        kind_(kind),
        fields_(std::move(fields)),
        message_(render_fields(fields_, false)) {}
  static std::vector<ErrorField> at_least_one(std::vector<ErrorField> fields) {
    if (fields.empty()) fields.push_back({});
    return fields;
  }

  ErrorKind kind_;
  std::vector<ErrorField> fields_;
  std::string message_;
};

// `cause` seen from an outer input: a first field at `pointer` saying `context` (what of
// the outer input was refused: "--map m.json is refused", "/scene: not a scene file"), then
// the cause's own fields, each pointer placed under `within` (where the cause's document
// sits in the outer one: "/scene" for a scene field of a sweep description; "" where the
// cause is about another file). The cause travels as data, its kind (unless `kind` says
// another) and its pointers intact for the HTTP API's error list and the CLI's exit code,
// not folded into one message; what() reads the context, then one line per field of the
// cause. The way every layer adds context to an inner error.
inline Error with_cause(const Error& cause, std::string pointer, std::string context,
                        const std::string& within, std::optional<ErrorKind> kind = {}) {
  std::vector<ErrorField> fields = {{std::move(pointer), std::move(context), ""}};
  for (ErrorField f : cause.fields()) {
    f.pointer = within + f.pointer;
    fields.push_back(std::move(f));
  }
  return Error(kind.value_or(cause.kind()), std::move(fields));
}

// Words as a message lists them: "a, b, c" for separator ", ".
inline std::string join_words(const std::vector<std::string>& words, std::string_view separator) {
  std::string text;
  for (const std::string& w : words) {
    if (!text.empty()) text += separator;
    text += w;
  }
  return text;
}

// A number as a message shows it: shortest %g form, e.g. 2e-07, 0.3, 18000.
inline std::string number_text(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

}  // namespace granudamp
