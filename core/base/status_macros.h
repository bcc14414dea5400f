// The one way errors pass up: a function that fails returns its Status, and the caller either
// handles it or passes it on with these macros.
//   ASTROCONV_RETURN_IF_ERROR(writer.Close());
//   ASTROCONV_ASSIGN_OR_RETURN(const FocalPlane plane, LayoutFromFlags(flags));
// The second declares (or assigns) its left side in the enclosing scope; the StatusOr's value is
// moved out. Both work in functions returning absl::Status or absl::StatusOr<T>.
#ifndef ASTROCONV_CORE_BASE_STATUS_MACROS_H_
#define ASTROCONV_CORE_BASE_STATUS_MACROS_H_

#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define ASTROCONV_RETURN_IF_ERROR(expr)                                   \
  do {                                                                    \
    if (absl::Status astroconv_status_ = (expr); !astroconv_status_.ok()) \
      return astroconv_status_;                                           \
  } while (false)

#define ASTROCONV_STATUS_CONCAT_INNER(a, b) a##b
#define ASTROCONV_STATUS_CONCAT(a, b) ASTROCONV_STATUS_CONCAT_INNER(a, b)
#define ASTROCONV_ASSIGN_OR_RETURN(lhs, expr) \
  ASTROCONV_ASSIGN_OR_RETURN_IMPL(ASTROCONV_STATUS_CONCAT(astroconv_statusor_, __LINE__), lhs, expr)
#define ASTROCONV_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                                    \
  if (!tmp.ok()) return std::move(tmp).status();        \
  lhs = *std::move(tmp)

#endif  // ASTROCONV_CORE_BASE_STATUS_MACROS_H_
