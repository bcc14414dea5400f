#include "core/features.h"

#include <algorithm>
#include <limits>

namespace astroconv {

FeatureBuilder::FeatureBuilder(const FocalPlane& plane, bool with_parity, ParityEncoding encoding)
    : with_parity_(with_parity), encoding_(encoding) {
  hoods_.resize(static_cast<size_t>(plane.robot_count()));
  for (const RobotSite& r : plane.robots()) {
    auto& h = hoods_[static_cast<size_t>(r.id)];
    h.push_back(r.id);
    h.insert(h.end(), r.neighbours.begin(), r.neighbours.end());  // already ascending
  }
}

int FeatureBuilder::Dimension(int robot) const {
  return static_cast<int>(Neighbourhood(robot).size()) * (with_parity_ ? 3 : 2);
}

void FeatureBuilder::Raw(int robot, const Vec2* targets, const Parity* parity, double* out) const {
  for (int id : Neighbourhood(robot)) {
    const Vec2 t = targets[id];
    *out++ = t.x;
    *out++ = t.y;
    if (with_parity_) *out++ = parity[id] == Parity::kClockwise ? 0.0 : 1.0;
  }
}

FeatureScaling FeatureBuilder::FitScaling(int robot, const std::vector<double>& rows) const {
  const size_t d = static_cast<size_t>(Dimension(robot));
  FeatureScaling s;
  s.min.assign(d, std::numeric_limits<double>::infinity());
  s.max.assign(d, -std::numeric_limits<double>::infinity());
  for (size_t r = 0; r + d <= rows.size(); r += d) {
    for (size_t k = 0; k < d; ++k) {
      s.min[k] = std::min(s.min[k], rows[r + k]);
      s.max[k] = std::max(s.max[k], rows[r + k]);
    }
  }
  for (size_t k = 0; k < d; ++k) {
    if (IsParity(static_cast<int>(k)) || rows.empty()) s.min[k] = s.max[k] = 0.0;
  }
  return s;
}

void FeatureBuilder::Scale(int robot, const FeatureScaling& scaling, double* f) const {
  const int d = Dimension(robot);
  for (int k = 0; k < d; ++k) {
    const size_t kk = static_cast<size_t>(k);
    if (IsParity(k)) {
      f[k] = f[k] < 0.5 ? encoding_.clockwise : encoding_.counter_clockwise;
      continue;
    }
    const double span = scaling.max[kk] - scaling.min[kk];
    f[k] = span > 0.0 ? 2.0 * (f[k] - scaling.min[kk]) / span - 1.0 : 0.0;
  }
}

}  // namespace astroconv
