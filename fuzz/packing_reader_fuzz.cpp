// The packing-file reader (engine/packing.hpp): any text is a list of spheres inside the
// link, each radius positive and finite, or an Error naming the line.
#include <cmath>
#include <sstream>

#include "engine/packing.hpp"
#include "fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace granudamp;
  fuzz::refused_or_read([&] {
    std::istringstream in{std::string(fuzz::text_of(data, size))};
    const LinkSpec link;  // the default link: 0.3 m long, 0.04 m bore
    for (const Sphere& s : read_packing(in, "fuzz input", link)) {
      if (!(s.radius_m > 0) || !std::isfinite(s.radius_m) || !s.centre_m.allFinite()) {
        __builtin_trap();
      }
    }
  });
  return 0;
}
