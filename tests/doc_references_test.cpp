// Every reference from the code to a section of the documentation, written as a doc's path
// followed by its heading in quotes (docs/model.md "Link dynamics"), names a section that
// exists: a heading (# lines, outside code blocks) or a run-in bold heading (a line
// beginning **Mass and count.**), equal to the quoted words or beginning with them up to
// a word's end ("Small beds" names "Small beds: no OpenMP region ..."), backticks ignored.
// A renamed heading breaks this test, not silently a reader's way.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace {

namespace fs = std::filesystem;
const fs::path kTop = GRANUDAMP_SOURCE_DIR;

std::string text_of(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string without_backticks(std::string text) {
  std::erase(text, '`');
  return text;
}

// The sections of a Markdown file.
std::set<std::string> headings_of(const fs::path& doc) {
  std::set<std::string> headings;
  std::istringstream lines(text_of(doc));
  bool in_code = false;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("```", 0) == 0) in_code = !in_code;
    if (in_code) continue;
    if (line.rfind('#', 0) == 0) {
      const std::size_t start = line.find_first_not_of("# ");
      if (start != std::string::npos) headings.insert(without_backticks(line.substr(start)));
    } else if (line.rfind("**", 0) == 0) {
      const std::size_t end = line.find("**", 2);
      if (end == std::string::npos) continue;
      std::string heading = without_backticks(line.substr(2, end - 2));
      if (!heading.empty() && heading.back() == '.') heading.pop_back();
      headings.insert(heading);
    }
  }
  return headings;
}

bool names_a_heading(const std::set<std::string>& headings, const std::string& quoted) {
  for (const std::string& heading : headings) {
    if (heading == quoted) return true;
    if (heading.size() > quoted.size() && heading.compare(0, quoted.size(), quoted) == 0 &&
        !std::isalnum(static_cast<unsigned char>(heading[quoted.size()]))) {
      return true;
    }
  }
  return false;
}

bool is_source(const fs::path& file) {
  static const std::set<std::string> kExtensions = {".cpp", ".hpp",   ".h",    ".sh", ".py",
                                                    ".js",  ".cmake", ".json", ".txt"};
  return kExtensions.count(file.extension().string()) > 0 || file.filename() == "Dockerfile";
}

struct Reference {
  std::string where;  // file:line
  std::string doc;    // docs/model.md
  std::string heading;
};

// Each doc path followed, after white space and comment marks only, by a quoted heading.
std::vector<Reference> references_in(const fs::path& file) {
  std::vector<Reference> found;
  const std::string text = text_of(file);
  const auto is_name = [](char c) {
    return std::islower(static_cast<unsigned char>(c)) ||
           std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '_';
  };
  for (std::size_t at = text.find("docs/"); at != std::string::npos;
       at = text.find("docs/", at + 5)) {
    std::size_t end = at + 5;
    while (end < text.size() && is_name(text[end])) ++end;
    if (end == at + 5 || text.compare(end, 3, ".md") != 0) continue;
    const std::string doc = text.substr(at, end + 3 - at);
    std::size_t quote = end + 3;
    while (quote < text.size() &&
           std::string_view(" \t\r\n/#*").find(text[quote]) != std::string_view::npos) {
      ++quote;
    }
    if (quote >= text.size() || text[quote] != '"') continue;
    const std::size_t close = text.find_first_of("\"\n", quote + 1);
    if (close == std::string::npos || text[close] != '"') continue;
    const std::size_t line = 1 + static_cast<std::size_t>(std::count(
                                     text.begin(), text.begin() + static_cast<long>(at), '\n'));
    found.push_back({fs::relative(file, kTop).string() + ":" + std::to_string(line), doc,
                     text.substr(quote + 1, close - quote - 1)});
  }
  return found;
}

TEST(DocReferences, EveryQuotedHeadingTheCodeCitesExists) {
  std::map<std::string, std::set<std::string>> headings;
  int checked = 0;
  std::vector<std::string> broken;
  for (const char* dir : {"engine", "sweeper", "results", "server", "app", "jsonschema", "fuzz",
                          "bench", "tests", "scripts", "docker", "schemas"}) {
    if (!fs::exists(kTop / dir)) continue;
    for (const auto& entry : fs::recursive_directory_iterator(kTop / dir)) {
      if (!entry.is_regular_file() || !is_source(entry.path())) continue;
      if (entry.path().string().find("/node_modules/") != std::string::npos) continue;
      for (const Reference& r : references_in(entry.path())) {
        ++checked;
        if (!headings.count(r.doc)) {
          headings[r.doc] =
              fs::exists(kTop / r.doc) ? headings_of(kTop / r.doc) : std::set<std::string>{};
        }
        if (!names_a_heading(headings[r.doc], without_backticks(r.heading))) {
          broken.push_back(r.where + ": " + r.doc + " \"" + r.heading + "\"");
        }
      }
    }
  }
  // The code cites its docs this way in some 75 places: a scan that finds far fewer has
  // stopped reading them.
  EXPECT_GE(checked, 50);
  std::string list;
  for (const std::string& b : broken) list += "\n  " + b;
  EXPECT_TRUE(broken.empty()) << broken.size() << " references name no heading:" << list;
}

}  // namespace
