// Checks for programmer errors: a failed check prints where and why, then aborts.
// Recoverable failures (bad input, bad files) use absl::Status instead.
#ifndef ASTROCONV_CORE_BASE_CHECK_H_
#define ASTROCONV_CORE_BASE_CHECK_H_

#include <cstdio>
#include <cstdlib>

#define ASTROCONV_CHECK(cond)                                                       \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      std::fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                 \
    }                                                                               \
  } while (false)

#endif  // ASTROCONV_CORE_BASE_CHECK_H_
