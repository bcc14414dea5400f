// Plane geometry used by the kinematics and the collision model: points and the distances
// between points and segments. All lengths in millimetres.
#ifndef ASTROCONV_CORE_PLANE_GEOMETRY_H_
#define ASTROCONV_CORE_PLANE_GEOMETRY_H_

#include <algorithm>
#include <cmath>

namespace astroconv {

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
};

// Exact equality (the same doubles), for tests and bookkeeping.
inline bool operator==(Vec2 a, Vec2 b) { return a.x == b.x && a.y == b.y; }
inline Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
inline Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
inline Vec2 operator*(double s, Vec2 a) { return {s * a.x, s * a.y}; }
inline double Dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
inline double Cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
inline double Norm(Vec2 a) { return std::sqrt(Dot(a, a)); }

// A closed segment from `a` to `b`.
struct Segment {
  Vec2 a;
  Vec2 b;
};

// Squared distance from point `p` to the closed segment `s`.
double PointSegmentDistanceSq(Vec2 p, const Segment& s);

// Squared distance between two closed segments (0 when they cross or touch, up to rounding).
// Inline: it is the simulator's innermost operation.
inline double SegmentDistanceSq(const Segment& s, const Segment& t) {
  // Closest points of two segments (Ericson, Real-Time Collision Detection, 5.1.9): minimise
  // |s.a + u d1 - (t.a + v d2)|^2 over u, v in [0, 1], clamping one parameter at a time.
  const Vec2 d1 = s.b - s.a;
  const Vec2 d2 = t.b - t.a;
  const Vec2 r = s.a - t.a;
  const double a = Dot(d1, d1);
  const double e = Dot(d2, d2);
  const double f = Dot(d2, r);
  if (a <= 0.0 && e <= 0.0) return Dot(r, r);
  double u = 0.0;
  double v = 0.0;
  if (a <= 0.0) {
    v = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = Dot(d1, r);
    if (e <= 0.0) {
      u = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = Dot(d1, d2);
      const double denom = a * e - b * b;  // >= 0; 0 when parallel
      u = denom > 0.0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      v = (b * u + f) / e;
      if (v < 0.0) {
        v = 0.0;
        u = std::clamp(-c / a, 0.0, 1.0);
      } else if (v > 1.0) {
        v = 1.0;
        u = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  const Vec2 w = r + u * d1 - v * d2;
  return Dot(w, w);
}

// SegmentDistanceSq for two segments that both have squared length `len_sq` > 0 (beta arms):
// the same closest-point computation with the divisions by the lengths precomputed; u_out and
// v_out get the closest points' parameters (s.a + u (s.b - s.a), t.a + v (t.b - t.a)).
inline double SegmentDistanceSqSameLength(const Segment& s, const Segment& t, double len_sq,
                                          double inv_len_sq, double& u_out, double& v_out) {
  const Vec2 d1 = s.b - s.a;
  const Vec2 d2 = t.b - t.a;
  const Vec2 r = s.a - t.a;
  const double f = Dot(d2, r);
  const double c = Dot(d1, r);
  const double b = Dot(d1, d2);
  const double denom = len_sq * len_sq - b * b;  // >= 0; 0 when parallel
  double u = denom > 0.0 ? std::clamp((b * f - c * len_sq) / denom, 0.0, 1.0) : 0.0;
  double v = (b * u + f) * inv_len_sq;
  if (v < 0.0) {
    v = 0.0;
    u = std::clamp(-c * inv_len_sq, 0.0, 1.0);
  } else if (v > 1.0) {
    v = 1.0;
    u = std::clamp((b - c) * inv_len_sq, 0.0, 1.0);
  }
  u_out = u;
  v_out = v;
  const Vec2 w = r + u * d1 - v * d2;
  return Dot(w, w);
}

// The same, without the closest points' parameters.
inline double SegmentDistanceSqSameLength(const Segment& s, const Segment& t, double len_sq,
                                          double inv_len_sq) {
  double u, v;
  return SegmentDistanceSqSameLength(s, t, len_sq, inv_len_sq, u, v);
}

inline double SegmentDistance(const Segment& s, const Segment& t) {
  return std::sqrt(SegmentDistanceSq(s, t));
}

}  // namespace astroconv

#endif  // ASTROCONV_CORE_PLANE_GEOMETRY_H_
