#include "files.hpp"

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "engine/error.hpp"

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

}  // namespace granudamp::io
