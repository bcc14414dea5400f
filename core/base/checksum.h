// FNV-1a, 64 bit: the checksum of datasets and bundles. Chosen because it is a published
// standard that any tool (a few lines of Python) can recompute over the documented byte layout.
#ifndef ASTROCONV_CORE_BASE_CHECKSUM_H_
#define ASTROCONV_CORE_BASE_CHECKSUM_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace astroconv {

class Fnv1a64 {
 public:
  static constexpr std::uint64_t kOffsetBasis = 0xcbf29ce484222325ULL;
  static constexpr std::uint64_t kPrime = 0x100000001b3ULL;

  void Update(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    std::uint64_t h = hash_;
    for (std::size_t i = 0; i < size; ++i) {
      h ^= p[i];
      h *= kPrime;
    }
    hash_ = h;
  }
  void Update(std::string_view s) { Update(s.data(), s.size()); }
  template <typename T>
  void UpdateValue(const T& v) {
    Update(&v, sizeof(T));
  }

  std::uint64_t value() const { return hash_; }
  // 16 lower-case hex digits.
  std::string Hex() const;

 private:
  std::uint64_t hash_ = kOffsetBasis;
};

std::string HashHex(std::uint64_t h);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_BASE_CHECKSUM_H_
