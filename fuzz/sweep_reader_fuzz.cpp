// The sweep reader (sweeper/sweeps/sweep.hpp): any text is a sweep or an Error, and a sweep it
// accepts expands into exactly the jobs it counted. The job cap is small so that one
// input costs little; the reader counts before it expands, so the cap is what bounds it.
#include "fuzz/fuzz_support.hpp"
#include "sweeper/sweeps/sweep.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace granudamp;
  constexpr int kMostJobs = 64;
  fuzz::refused_or_read([&] {
    const sweeper::Sweep sweep =
        sweeper::parse_sweep(fuzz::text_of(data, size), GRANUDAMP_SOURCE_DIR "/examples/sweeps",
                             "fuzz input", kMostJobs);
    const std::vector<sweeper::Job> jobs = sweeper::expand(sweep);
    if (jobs.size() != sweep.job_count || jobs.size() > kMostJobs) __builtin_trap();
  });
  return 0;
}
