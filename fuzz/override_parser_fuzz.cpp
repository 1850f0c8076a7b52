// The override parser (engine/io/scene_json.hpp, `--set PATH=VALUE` and a sweep's
// "set"): any text is an override or an Error, and applying it to the quick scene gives
// a scene or an Error.
#include <fstream>
#include <sstream>

#include "engine/io/scene_json.hpp"
#include "fuzz/fuzz_support.hpp"

namespace {

const std::string& quick_scene_text() {
  static const std::string text = [] {
    std::ifstream in(GRANUDAMP_SOURCE_DIR "/examples/scenes/quick.json");
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  }();
  return text;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace granudamp;
  fuzz::refused_or_read([&] {
    const io::Override o = io::parse_override(fuzz::text_of(data, size));
    if (o.pointer.empty() || o.pointer[0] != '/') __builtin_trap();
    io::parse_scene(quick_scene_text(), {o}, "quick.json");
  });
  return 0;
}
