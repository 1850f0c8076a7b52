#pragma once
// The dashboard's files, compiled into the binary (server/embed_files.cmake writes the
// definition from server/dashboard/ at build time; internal to server/).
#include <cstddef>
#include <string_view>
#include <vector>

namespace granudamp::server {

struct EmbeddedFile {
  const char* path;  // relative to server/dashboard/: "index.html", "vendor/uPlot.min.css"
  const unsigned char* data;
  std::size_t size;
  std::string_view text() const { return {reinterpret_cast<const char*>(data), size}; }
};

// Every file under server/dashboard/, sorted by path.
const std::vector<EmbeddedFile>& dashboard_files();

}  // namespace granudamp::server
