// The scene reader (engine/io/scene_json.hpp): any text is a scene or an Error, and a
// scene it accepts is reproduced by reading its canonical form back.
#include "engine/io/scene_json.hpp"
#include "fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace granudamp;
  fuzz::refused_or_read([&] {
    const Scene scene = io::parse_scene(fuzz::text_of(data, size), {}, "fuzz input");
    const std::string canonical = io::canonical_scene_json(scene);
    if (io::canonical_scene_json(io::parse_scene(canonical)) != canonical) __builtin_trap();
  });
  return 0;
}
