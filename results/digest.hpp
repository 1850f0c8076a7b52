#pragma once
// SHA-256 (FIPS 180-4) as lowercase hex: the content hash behind a sweep's
// description_hash, and available to whoever needs a stable identity for a text (a job's
// canonical scene plus the engine's model version). Written here because the project links
// no crypto library and a resume key must not collide by accident as a short hash could.
#include <string>
#include <string_view>

namespace granudamp::results {

std::string sha256_hex(std::string_view bytes);

}  // namespace granudamp::results
