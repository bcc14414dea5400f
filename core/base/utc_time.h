// The UTC timestamps astroconv writes into bundles and logs ("2026-12-13T18:05:25Z").
#ifndef ASTROCONV_CORE_BASE_UTC_TIME_H_
#define ASTROCONV_CORE_BASE_UTC_TIME_H_

#include <ctime>
#include <string>

namespace astroconv {

inline std::string UtcTimestamp() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace astroconv

#endif  // ASTROCONV_CORE_BASE_UTC_TIME_H_
