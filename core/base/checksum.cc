#include "core/base/checksum.h"

#include "absl/strings/str_format.h"

namespace astroconv {

std::string HashHex(std::uint64_t h) { return absl::StrFormat("%016x", h); }

std::string Fnv1a64::Hex() const { return HashHex(hash_); }

}  // namespace astroconv
