#include "files.hpp"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>

#include "engine/error.hpp"
#include "engine/io/json_text.hpp"
#include "jsonschema/validator.hpp"

namespace granudamp::io {

std::string schema_dir() {
  if (const char* env = std::getenv("GRANUDAMP_SCHEMA_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
  return GRANUDAMP_SCHEMA_DIR;
}

std::string read_text(const std::filesystem::path& file, std::string_view what) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  // The error_code form: a name the system refuses (too long, say) is a file that cannot be
  // read, not a filesystem_error thrown past every caller.
  std::error_code unreadable;
  const bool regular = std::filesystem::is_regular_file(file, unreadable);
  if (in && regular) text << in.rdbuf();
  if (!in || in.bad() || !regular) {
    throw Error(ErrorKind::refused, "",
                "cannot read " + std::string(what) + " " + echoed(file.string()),
                "a readable file");
  }
  return std::move(text).str();
}

void write_text(const std::filesystem::path& file, std::string_view text) {
  const std::filesystem::path partial = file.string() + ".partial";
  // stdio rather than a stream: its errors keep errno, which names the reason.
  std::FILE* out = std::fopen(partial.c_str(), "wb");
  int error = out == nullptr ? errno : 0;
  if (out != nullptr) {
    if (std::fwrite(text.data(), 1, text.size(), out) != text.size() || std::fflush(out) != 0) {
      error = errno;
    }
    if (std::fclose(out) != 0 && error == 0) error = errno;
  }
  std::error_code renamed;
  if (error == 0) std::filesystem::rename(partial, file, renamed);
  if (error != 0 || renamed) {
    std::error_code ignored;
    std::filesystem::remove(partial, ignored);
    throw Error(ErrorKind::failed, "", "cannot write " + file.string() + ": " +
                        (error != 0 ? std::string(std::strerror(error)) : renamed.message()));
  }
}

const jsonschema::Validator& schema_validator(const std::string& name) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<const jsonschema::Validator>> loaded;
  const std::filesystem::path file = std::filesystem::path(schema_dir()) / (name + ".schema.json");
  const std::lock_guard lock(mutex);
  std::unique_ptr<const jsonschema::Validator>& validator = loaded[file.string()];
  if (!validator) {
    try {
      validator = std::make_unique<const jsonschema::Validator>(
          read_json(read_text(file, name + " schema"), file.string()));
    } catch (const std::exception& e) {
      throw unusable_schema(file, name, e);
    }
  }
  return *validator;
}

Error unusable_schema(const std::filesystem::path& file, const std::string& name,
                      const std::exception& e) {
  const std::string context = name + " schema " + file.string() +
                              " is unusable (set GRANUDAMP_SCHEMA_DIR to the directory of " + name +
                              ".schema.json)";
  if (const auto* error = dynamic_cast<const Error*>(&e)) {
    return with_cause(*error, "", context, "", ErrorKind::failed);
  }
  return Error(ErrorKind::failed, {{"", context, ""}, {"", e.what(), ""}});
}

}  // namespace granudamp::io
