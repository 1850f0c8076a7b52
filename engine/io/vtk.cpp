#include "engine/io/vtk.hpp"

#include <charconv>
#include <cstdio>

#include "engine/error.hpp"
#include "engine/io/files.hpp"

namespace granudamp::io {
namespace {

void append(std::string& out, double value) {
  char buffer[32];
  out.append(buffer, std::to_chars(buffer, buffer + sizeof buffer, value).ptr);
}
void append(std::string& out, long value) {
  char buffer[24];
  out.append(buffer, std::to_chars(buffer, buffer + sizeof buffer, value).ptr);
}

// One <DataArray> of `count` tuples; `put(out, i)` appends tuple i.
template <class Put>
void data_array(std::string& out, const char* type, const char* name, int components,
                std::size_t count, Put put) {
  out += "        <DataArray type=\"";
  out += type;
  out += "\" Name=\"";
  out += name;
  out += "\" NumberOfComponents=\"" + std::to_string(components) + "\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < count; ++i) {
    out += "          ";
    put(out, i);
    out += '\n';
  }
  out += "        </DataArray>\n";
}

void put_vec3(std::string& out, const Vec3& v) {
  append(out, v.x());
  out += ' ';
  append(out, v.y());
  out += ' ';
  append(out, v.z());
}

}  // namespace

SnapshotWriter::SnapshotWriter(std::filesystem::path directory) : directory_(std::move(directory)) {
  std::error_code error;
  std::filesystem::create_directories(directory_, error);
  if (error || !std::filesystem::is_directory(directory_)) {
    throw Error(ErrorKind::failed, "", "cannot create the VTK directory " + directory_.string() +
                        (error ? ": " + error.message() : std::string()));
  }
}

SnapshotWriter::~SnapshotWriter() {
  if (collection_current_) return;
  try {
    finish();
  } catch (...) {
    // A destructor must not throw; the snapshot files themselves are already written.
  }
}

void SnapshotWriter::write(const Snapshot& snapshot) {
  if (snapshot.position_m == nullptr) throw Error(ErrorKind::failed, "", "a VTK snapshot needs positions");
  const std::vector<Vec3>& position = *snapshot.position_m;
  const std::size_t n = position.size();
  const auto check_size = [&](std::size_t size, const char* what) {
    if (size != n) {
      throw Error(ErrorKind::failed, "", std::string("snapshot has ") + std::to_string(size) + " " + what + " for " +
                          std::to_string(n) + " positions");
    }
  };

  std::string text =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "header_type=\"UInt64\">\n"
      "  <PolyData>\n"
      "    <FieldData>\n"
      "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" "
      "format=\"ascii\">";
  append(text, snapshot.t_s);
  text += "</DataArray>\n    </FieldData>\n";
  text += "    <Piece NumberOfPoints=\"" + std::to_string(n) + "\" NumberOfVerts=\"" +
          std::to_string(n) +
          "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
          "      <PointData Scalars=\"radius_m\" Vectors=\"velocity_m_s\">\n";
  if (const auto* velocity = snapshot.velocity_m_s) {
    check_size(velocity->size(), "velocities");
    data_array(text, "Float64", "velocity_m_s", 3, n,
               [&](std::string& out, std::size_t i) { put_vec3(out, (*velocity)[i]); });
  }
  if (const auto* radius = snapshot.radius_m) {
    check_size(radius->size(), "radii");
    data_array(text, "Float64", "radius_m", 1, n,
               [&](std::string& out, std::size_t i) { append(out, (*radius)[i]); });
  }
  if (const auto* contacts = snapshot.contact_count) {
    check_size(contacts->size(), "contact counts");
    data_array(text, "Int32", "contact_count", 1, n,
               [&](std::string& out, std::size_t i) { append(out, long{(*contacts)[i]}); });
  }
  text += "      </PointData>\n      <Points>\n";
  data_array(text, "Float64", "position_m", 3, n,
             [&](std::string& out, std::size_t i) { put_vec3(out, position[i]); });
  // One vertex cell per particle: without cells ParaView draws no points.
  text += "      </Points>\n      <Verts>\n";
  data_array(text, "Int64", "connectivity", 1, n,
             [](std::string& out, std::size_t i) { append(out, static_cast<long>(i)); });
  data_array(text, "Int64", "offsets", 1, n,
             [](std::string& out, std::size_t i) { append(out, static_cast<long>(i + 1)); });
  text += "      </Verts>\n    </Piece>\n  </PolyData>\n</VTKFile>\n";

  char name[32];
  std::snprintf(name, sizeof name, "snapshot_%06zu.vtp", times_.size());
  write_text(directory_ / name, text);
  times_.emplace_back(snapshot.t_s, name);
  collection_current_ = false;
}

void SnapshotWriter::finish() {
  std::string text =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      "  <Collection>\n";
  for (const auto& [t_s, file] : times_) {
    text += "    <DataSet timestep=\"";
    append(text, t_s);
    text += "\" group=\"\" part=\"0\" file=\"" + file + "\"/>\n";
  }
  text += "  </Collection>\n</VTKFile>\n";
  write_text(directory_ / "snapshots.pvd", text);
  collection_current_ = true;
}

}  // namespace granudamp::io
