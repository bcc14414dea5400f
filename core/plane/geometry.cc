#include "core/plane/geometry.h"

#include <algorithm>

namespace astroconv {

double PointSegmentDistanceSq(Vec2 p, const Segment& s) {
  const Vec2 d = s.b - s.a;
  const Vec2 w = p - s.a;
  const double len_sq = Dot(d, d);
  double t = len_sq > 0.0 ? Dot(w, d) / len_sq : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const Vec2 closest = s.a + t * d;
  const Vec2 e = p - closest;
  return Dot(e, e);
}

}  // namespace astroconv
