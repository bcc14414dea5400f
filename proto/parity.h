// The API's parity enum (proto/astroconv/v1/convergence.proto) for the core's: one mapping for
// the server's responses and the clients' requests.
#ifndef ASTROCONV_PROTO_PARITY_H_
#define ASTROCONV_PROTO_PARITY_H_

#include "astroconv/v1/convergence.pb.h"
#include "core/plane/robot.h"

namespace astroconv {

inline v1::Parity ToProtoParity(Parity p) {
  return p == Parity::kClockwise ? v1::PARITY_CLOCKWISE : v1::PARITY_COUNTER_CLOCKWISE;
}

}  // namespace astroconv

#endif  // ASTROCONV_PROTO_PARITY_H_
