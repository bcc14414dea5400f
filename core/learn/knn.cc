#include "core/learn/knn.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace astroconv {

KnnBaseline::KnnBaseline(const FocalPlane& plane, KnnParams params) : params_(params) {
  hoods_.resize(static_cast<size_t>(plane.robot_count()));
  for (int j = 0; j < plane.robot_count(); ++j) hoods_[static_cast<size_t>(j)].push_back(j);
  for (auto [a, b] : plane.RobotPairsWithin(params_.radius_mm)) {
    hoods_[static_cast<size_t>(a)].push_back(b);
    hoods_[static_cast<size_t>(b)].push_back(a);
  }
  for (auto& h : hoods_) std::sort(h.begin(), h.end());
}

std::vector<std::vector<double>> KnnBaseline::Predict(const Dataset& train,
                                                      const std::vector<int>& train_runs,
                                                      const Dataset& query,
                                                      const std::vector<int>& query_runs,
                                                      const std::vector<int>& robots) const {
  const size_t nq = query_runs.size();
  const size_t nt = train_runs.size();
  std::vector<std::vector<double>> sum(nq, std::vector<double>(robots.size(), 0.0));
  std::vector<int> count(robots.size(), 0);
  // Per robot asked about: its weight w_i from the training outcomes.
  std::vector<double> weight(robots.size());
  for (size_t r = 0; r < robots.size(); ++r) {
    long conv = 0;
    for (int t : train_runs) conv += train.converged(t, robots[r]) ? 1 : 0;
    const long nonconv = static_cast<long>(nt) - conv;
    weight[r] = nonconv > 0 ? static_cast<double>(conv) / static_cast<double>(nonconv) : 1.0;
  }
  // The neighbourhoods that contain at least one robot asked about.
  std::set<int> centres;
  for (int i : robots) {
    for (int j : Neighbourhood(i)) centres.insert(j);  // i in hood(j) <=> j in hood(i)
  }
  const size_t k = std::min(static_cast<size_t>(params_.k), nt);
  std::vector<double> dist(nt);
  std::vector<int> order(nt);
  for (int j : centres) {
    const auto& hood = Neighbourhood(j);
    const size_t m = hood.size();
    // The training runs' targets over this neighbourhood, contiguous.
    std::vector<Vec2> train_targets(nt * m);
    for (size_t t = 0; t < nt; ++t) {
      for (size_t h = 0; h < m; ++h)
        train_targets[t * m + h] = train.target(train_runs[t], hood[h]);
    }
    // The robots asked about that this neighbourhood contains.
    std::vector<size_t> members;
    for (size_t r = 0; r < robots.size(); ++r) {
      if (std::binary_search(hood.begin(), hood.end(), robots[r])) members.push_back(r);
    }
    for (size_t r : members) ++count[r];
    std::vector<Vec2> q(m);
    for (size_t qi = 0; qi < nq; ++qi) {
      for (size_t h = 0; h < m; ++h) q[h] = query.target(query_runs[qi], hood[h]);
      for (size_t t = 0; t < nt; ++t) {
        double s = 0.0;
        const Vec2* tt = &train_targets[t * m];
        for (size_t h = 0; h < m; ++h) {
          const double dx = q[h].x - tt[h].x, dy = q[h].y - tt[h].y;
          s += std::sqrt(dx * dx + dy * dy);
        }
        dist[t] = s;
        order[t] = static_cast<int>(t);
      }
      std::nth_element(
          order.begin(), order.begin() + static_cast<std::ptrdiff_t>(k - 1), order.end(),
          [&](int a, int b) {
            return dist[static_cast<size_t>(a)] < dist[static_cast<size_t>(b)] ||
                   (dist[static_cast<size_t>(a)] == dist[static_cast<size_t>(b)] && a < b);
          });
      for (size_t r : members) {
        long conv = 0;
        for (size_t n = 0; n < k; ++n)
          conv += train.converged(train_runs[static_cast<size_t>(order[n])], robots[r]) ? 1 : 0;
        const double nonconv = static_cast<double>(static_cast<long>(k) - conv);
        const double denom = static_cast<double>(conv) + weight[r] * nonconv;
        sum[qi][r] += denom > 0 ? static_cast<double>(conv) / denom : 0.0;
      }
    }
  }
  for (auto& row : sum) {
    for (size_t r = 0; r < robots.size(); ++r) row[r] /= std::max(count[r], 1);
  }
  return sum;
}

}  // namespace astroconv
