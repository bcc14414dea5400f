#include "core/learn/tuning.h"

#include <utility>

#include "core/base/status_macros.h"
#include "core/learn/cross_validation.h"
#include "core/learn/knn.h"

namespace astroconv {

const GridPoint& PickGridPoint(const std::vector<GridPoint>& grid, double min_tpr, bool& met) {
  const GridPoint* best = nullptr;
  met = false;
  for (const auto& g : grid) {
    if (g.metrics.tpr >= min_tpr && (!best || g.metrics.ba > best->metrics.ba)) best = &g;
  }
  if (best) {
    met = true;
    return *best;
  }
  for (const auto& g : grid) {
    if (!best || g.metrics.tpr > best->metrics.tpr) best = &g;
  }
  return *best;
}

HyperTable Tuning::Case1() const {
  std::map<int, Hyper> h;
  for (const auto& [nt, t] : per_type) h[nt] = {t.case1.omega1, t.case1.sigma, knn_k};
  return HyperTable(std::move(h));
}

HyperTable Tuning::Case2() const {
  std::map<int, Hyper> h;
  for (const auto& [nt, t] : per_type) h[nt] = {t.case2.omega1, t.case2.sigma, knn_k};
  return HyperTable(std::move(h));
}

absl::StatusOr<Tuning> Tune(const Dataset& data, const FocalPlane& plane,
                            const FeatureBuilder& features, const TuningOptions& options,
                            const ParallelRunner& run) {
  if (options.folds < 2 || options.folds > data.runs())
    return absl::InvalidArgumentError("more folds than runs");
  if (options.robots.empty() || options.omegas.empty() || options.sigmas.empty() ||
      options.knn_ks.empty()) {
    return absl::InvalidArgumentError("an empty robot sample or grid");
  }
  const std::vector<int>& robots = options.robots;
  const auto folds = MakeFolds(data.runs(), options.folds, options.seed);
  const size_t nf = folds.size(), nr = robots.size(), nw = options.omegas.size(),
               ns = options.sigmas.size();

  // SVM grid: every (omega, sigma, robot, fold).
  std::vector<Metrics> cell(nw * ns * nr * nf);
  ASTROCONV_RETURN_IF_ERROR(run("tune: SVM grid", static_cast<int>(cell.size()), [&](int task) {
    size_t t = static_cast<size_t>(task);
    const size_t f = t % nf;
    t /= nf;
    const size_t r = t % nr;
    t /= nr;
    const size_t si = t % ns;
    t /= ns;
    const size_t wi = t;
    ASTROCONV_ASSIGN_OR_RETURN(const FoldResult fold,
                               SvmFold(data, features, robots[r],
                                       Hyper{options.omegas[wi], options.sigmas[si], 0}, folds, f));
    cell[static_cast<size_t>(task)] = fold.metrics;
    return absl::OkStatus();
  }));
  auto at = [&](size_t wi, size_t si, size_t r, size_t f) -> const Metrics& {
    return cell[((wi * ns + si) * nr + r) * nf + f];
  };
  std::map<int, std::vector<size_t>> robots_of_nt;
  for (size_t r = 0; r < nr; ++r) robots_of_nt[plane.NeighbourhoodType(robots[r])].push_back(r);
  Tuning out;
  out.folds = static_cast<int>(nf);
  for (const auto& [nt, rs] : robots_of_nt) {
    TypeTuning& tt = out.per_type[nt];
    for (size_t wi = 0; wi < nw; ++wi) {
      for (size_t si = 0; si < ns; ++si) {
        std::vector<Metrics> per_robot;
        for (size_t r : rs) {
          std::vector<Metrics> f_m;
          for (size_t f = 0; f < nf; ++f) f_m.push_back(at(wi, si, r, f));
          per_robot.push_back(MeanMetrics(f_m));
        }
        tt.grid.push_back({options.omegas[wi], options.sigmas[si], MeanMetrics(per_robot)});
      }
    }
    tt.case1 = PickGridPoint(tt.grid, 0.75, tt.case1_met);
    tt.case2 = PickGridPoint(tt.grid, 0.80, tt.case2_met);
  }
  // k-NN: one K for the whole swarm, the best balanced accuracy over the same robots and folds.
  const size_t nk = options.knn_ks.size();
  std::vector<std::vector<Metrics>> km(nk, std::vector<Metrics>(nr * nf));
  ASTROCONV_RETURN_IF_ERROR(run("tune: k-NN", static_cast<int>(nk * nf), [&](int task) {
    const size_t ki = static_cast<size_t>(task) / nf, f = static_cast<size_t>(task) % nf;
    const KnnBaseline knn(plane, KnnParams{options.knn_ks[ki], 36.0, 0.5});
    const std::vector<FoldResult> results = KnnFold(knn, data, robots, folds, f);
    for (size_t r = 0; r < nr; ++r) km[ki][r * nf + f] = results[r].metrics;
    return absl::OkStatus();
  }));
  out.knn_ba.resize(nk);
  for (size_t ki = 0; ki < nk; ++ki) {
    std::vector<Metrics> per_robot;
    for (size_t r = 0; r < nr; ++r) {
      per_robot.push_back(MeanMetrics(
          std::vector<Metrics>(km[ki].begin() + static_cast<std::ptrdiff_t>(r * nf),
                               km[ki].begin() + static_cast<std::ptrdiff_t>((r + 1) * nf))));
    }
    out.knn_ba[ki] = MeanMetrics(per_robot).ba;
  }
  size_t best_k = 0;
  for (size_t ki = 1; ki < nk; ++ki) {
    if (out.knn_ba[ki] > out.knn_ba[best_k]) best_k = ki;
  }
  out.knn_best = best_k;
  out.knn_k = options.knn_ks[best_k];
  out.knn_best_ba = out.knn_ba[best_k];
  return out;
}

}  // namespace astroconv
