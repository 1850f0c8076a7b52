// The optimisation reader (sweeper/optimise/optimisation.hpp): any text is an optimisation or an
// Error.
#include "fuzz/fuzz_support.hpp"
#include "sweeper/optimise/optimisation.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace granudamp;
  fuzz::refused_or_read([&] {
    sweeper::parse_optimisation(fuzz::text_of(data, size),
                                GRANUDAMP_SOURCE_DIR "/examples/optimisations", "fuzz input");
  });
  return 0;
}
