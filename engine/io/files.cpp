#include "files.hpp"

#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>

#include "engine/error.hpp"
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
  if (in && std::filesystem::is_regular_file(file)) text << in.rdbuf();
  if (!in || in.bad() || !std::filesystem::is_regular_file(file)) {
    throw Error("", "cannot read " + std::string(what) + " " + file.string() +
                        " (accepted: a readable file)");
  }
  return std::move(text).str();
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
          nlohmann::json::parse(read_text(file, name + " schema")));
    } catch (const Error&) {
      throw;
    } catch (const std::exception& e) {
      throw Error("", name + " schema " + file.string() + " is unusable: " + e.what() +
                          " (set GRANUDAMP_SCHEMA_DIR to the directory of " + name +
                          ".schema.json)");
    }
  }
  return *validator;
}

}  // namespace granudamp::io
