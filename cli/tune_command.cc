// astroconv tune: grid search of the SVM's (omega_1, sigma) per neighbourhood type and of the
// k-NN's K, by k-fold cross-validation of a stratified robot sample. Picks case I (max BA with
// TPR >= 75 %) and case II (max BA with TPR >= 80 %) as in the paper's tables, and writes
// hyperparameter files `train` and `evaluate` read. Tune on another dataset (another seed) than
// the one the reported figures come from.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/parallel.h"
#include "cli/report.h"
#include "core/base/json_writer.h"
#include "core/base/status_macros.h"
#include "core/learn/cross_validation.h"
#include "core/learn/knn.h"
#include "core/learn/svm_training.h"
#include "core/learn/trainer.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv tune --data FILE [--sample-per-type K] [--folds F] [--omega LIST] [--sigma LIST] "
    "[--knn-k LIST] [--features paper|clearance] --out HYPER.csv [--out-case2 FILE] [--report DIR] [--json]";

absl::StatusOr<std::vector<double>> NumberList(const Flags& flags, const std::string& name, const std::string& fallback) {
  std::vector<double> out;
  const std::string text = flags.Get(name, fallback);
  for (absl::string_view part : absl::StrSplit(absl::string_view(text), ',')) {
    double v = 0;
    if (!absl::SimpleAtod(part, &v) || !(v > 0)) {
      return absl::InvalidArgumentError(absl::StrFormat("--%s: '%s' is not a positive number", name, std::string(part)));
    }
    out.push_back(v);
  }
  return out;
}

struct GridPoint {
  double omega1, sigma;
  Metrics metrics;  // mean over the NT's sampled robots of their fold means
};

// The best point with TPR >= `min_tpr` by BA; when none reaches it, the one of highest TPR.
const GridPoint* Pick(const std::vector<GridPoint>& grid, double min_tpr, bool& met) {
  const GridPoint* best = nullptr;
  met = false;
  for (const auto& g : grid) {
    if (g.metrics.tpr >= min_tpr && (!best || g.metrics.ba > best->metrics.ba)) best = &g;
  }
  if (best) {
    met = true;
    return best;
  }
  for (const auto& g : grid) {
    if (!best || g.metrics.tpr > best->metrics.tpr) best = &g;
  }
  return best;
}

}  // namespace

absl::Status TuneCommand(const std::vector<std::string>& args) {
  std::vector<FlagSpec> specs = {
      {"data", true, "tuning dataset (not the one the reported figures come from)"},
      {"sample-per-type", true, "robots of each neighbourhood type cross-validated (default 3)"},
      {"folds", true, "folds (default 5)"},
      {"omega", true, "omega_1 grid, comma-separated (default 0.2,0.3,0.45,0.6,0.8,1.0)"},
      {"sigma", true, "sigma grid (default 0.7,0.9,1.2,1.6)"},
      {"knn-k", true, "k-NN K grid (default 11,21,51,101)"},
      {"out", true, "hyperparameter CSV for case I (max BA with TPR >= 0.75)"},
      {"out-case2", true, "hyperparameter CSV for case II (max BA with TPR >= 0.80)"},
      {"report", true, "directory for tune.md, grid data and figures"},
      {"seed", true, "seed of the folds and the robot sample (default 1)"},
  };
  for (FlagSpec& s : FeatureFlagSpecs()) specs.push_back(s);
  for (FlagSpec& s : JobFlagSpecs()) specs.push_back(s);
  Flags flags;
  const std::string cmd = "tune";
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on, ParseOrHelp(cmd, kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.Has("data") || !flags.Has("out")) return absl::InvalidArgumentError("--data and --out are required");
  auto per_type = flags.Int("sample-per-type", 3, 1, 100000);
  auto folds_n = flags.Int("folds", 5, 2, 100);
  auto seed = flags.UInt64("seed", 1);
  auto threads = ThreadsFromFlags(flags);
  auto omegas = NumberList(flags, "omega", "0.2,0.3,0.45,0.6,0.8,1.0");
  auto sigmas = NumberList(flags, "sigma", "0.7,0.9,1.2,1.6");
  auto ks = NumberList(flags, "knn-k", "11,21,51,101");
  for (const absl::Status& s : {per_type.status(), folds_n.status(), seed.status(), threads.status(), omegas.status(), sigmas.status(), ks.status()}) {
    if (!s.ok()) return s;
  }
  const auto start = std::chrono::steady_clock::now();
  ASTROCONV_ASSIGN_OR_RETURN(auto input, LoadLearningInput(flags));
  const Dataset* data = input.data.get();
  const FocalPlane* plane = input.plane.get();
  const FeatureBuilder& features = *input.features;
  const Scenario scenario = data->header().scenario;
  if (*folds_n > data->runs()) return absl::InvalidArgumentError("more folds than runs");
  const std::vector<int> robots = SampleRobotsPerType(*plane, static_cast<int>(*per_type), *seed);
  const auto folds = MakeFolds(data->runs(), static_cast<int>(*folds_n), *seed);
  const size_t nf = folds.size(), nr = robots.size(), nw = omegas->size(), ns = sigmas->size();
  SilenceLibsvm();

  // SVM grid: every (omega, sigma, robot, fold).
  std::vector<Metrics> cell(nw * ns * nr * nf);
  {
    Progress progress("tune: SVM grid", static_cast<long>(cell.size()), 0, !flags.Has("quiet"));
    ASTROCONV_RETURN_IF_ERROR(ParallelFor(static_cast<int>(cell.size()), *threads, [&](int task) {
      size_t t = static_cast<size_t>(task);
      const size_t f = t % nf; t /= nf;
      const size_t r = t % nr; t /= nr;
      const size_t si = t % ns; t /= ns;
      const size_t wi = t;
      ASTROCONV_ASSIGN_OR_RETURN(const FoldResult fold,
                                 SvmFold(*data, features, robots[r], Hyper{(*omegas)[wi], (*sigmas)[si], 0}, folds, f));
      cell[task] = fold.metrics;
      return absl::OkStatus();
    }, &progress));
  }
  auto at = [&](size_t wi, size_t si, size_t r, size_t f) -> const Metrics& { return cell[((wi * ns + si) * nr + r) * nf + f]; };
  std::map<int, std::vector<size_t>> robots_of_nt;
  for (size_t r = 0; r < nr; ++r) robots_of_nt[plane->NeighbourhoodType(robots[r])].push_back(r);
  std::map<int, std::vector<GridPoint>> grid;
  for (const auto& [nt, rs] : robots_of_nt) {
    for (size_t wi = 0; wi < nw; ++wi) {
      for (size_t si = 0; si < ns; ++si) {
        std::vector<Metrics> per_robot;
        for (size_t r : rs) {
          std::vector<Metrics> f_m;
          for (size_t f = 0; f < nf; ++f) f_m.push_back(at(wi, si, r, f));
          per_robot.push_back(MeanMetrics(f_m));
        }
        grid[nt].push_back({(*omegas)[wi], (*sigmas)[si], MeanMetrics(per_robot)});
      }
    }
  }
  // k-NN: one K for the whole swarm, the best balanced accuracy over the same robots and folds.
  std::vector<double> knn_ba(ks->size());
  {
    Progress progress("tune: k-NN", static_cast<long>(ks->size() * nf), 0, !flags.Has("quiet"));
    std::vector<std::vector<Metrics>> km(ks->size(), std::vector<Metrics>(nr * nf));
    ASTROCONV_RETURN_IF_ERROR(ParallelFor(static_cast<int>(ks->size() * nf), *threads, [&](int task) {
      const size_t ki = static_cast<size_t>(task) / nf, f = static_cast<size_t>(task) % nf;
      const KnnBaseline knn(*plane, KnnParams{static_cast<int>((*ks)[ki]), 36.0, 0.5});
      const std::vector<FoldResult> results = KnnFold(knn, *data, robots, folds, f);
      for (size_t r = 0; r < nr; ++r) km[ki][r * nf + f] = results[r].metrics;
      return absl::OkStatus();
    }, &progress));
    for (size_t ki = 0; ki < ks->size(); ++ki) {
      std::vector<Metrics> per_robot;
      for (size_t r = 0; r < nr; ++r) per_robot.push_back(MeanMetrics(std::vector<Metrics>(km[ki].begin() + static_cast<std::ptrdiff_t>(r * nf), km[ki].begin() + static_cast<std::ptrdiff_t>((r + 1) * nf))));
      knn_ba[ki] = MeanMetrics(per_robot).ba;
    }
  }
  size_t best_k = 0;
  for (size_t ki = 1; ki < ks->size(); ++ki) {
    if (knn_ba[ki] > knn_ba[best_k]) best_k = ki;
  }
  const int knn_k = static_cast<int>((*ks)[best_k]);

  std::map<int, Hyper> case1, case2;
  std::map<int, bool> met1, met2;
  JsonWriter w;
  w.BeginObject().Key("scenario").String(ScenarioName(scenario)).Key("robots").Int(static_cast<int64_t>(nr)).Key("folds").Int(static_cast<int64_t>(nf));
  w.Key("case1").BeginObject();
  for (const auto& [nt, g] : grid) {
    bool m1 = false, m2 = false;
    const GridPoint* p1 = Pick(g, 0.75, m1);
    const GridPoint* p2 = Pick(g, 0.80, m2);
    case1[nt] = {p1->omega1, p1->sigma, knn_k};
    case2[nt] = {p2->omega1, p2->sigma, knn_k};
    met1[nt] = m1;
    met2[nt] = m2;
    w.Key(absl::StrFormat("%d", nt)).BeginObject().Key("omega1").Double(p1->omega1).Key("sigma").Double(p1->sigma)
        .Key("tpr").Double(p1->metrics.tpr).Key("tnr").Double(p1->metrics.tnr).Key("ba").Double(p1->metrics.ba)
        .Key("tpr_constraint_met").Bool(m1).EndObject();
  }
  w.EndObject().Key("case2").BeginObject();
  for (const auto& [nt, g] : grid) {
    bool m = false;
    const GridPoint* p2 = Pick(g, 0.80, m);
    w.Key(absl::StrFormat("%d", nt)).BeginObject().Key("omega1").Double(p2->omega1).Key("sigma").Double(p2->sigma)
        .Key("tpr").Double(p2->metrics.tpr).Key("tnr").Double(p2->metrics.tnr).Key("ba").Double(p2->metrics.ba)
        .Key("tpr_constraint_met").Bool(m).EndObject();
  }
  w.EndObject().Key("knn_k").Int(knn_k).Key("knn_ba").Double(knn_ba[best_k]);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  w.Key("features").String(FeatureSetName(features.options().set));
  w.Key("seconds").Double(seconds).Key("hyper").String(flags.Get("out")).EndObject();
  ASTROCONV_RETURN_IF_ERROR(HyperTable(case1).WriteCsv(flags.Get("out")));
  if (flags.Has("out-case2")) {
    ASTROCONV_RETURN_IF_ERROR(HyperTable(case2).WriteCsv(flags.Get("out-case2")));
  }

  if (flags.Has("report")) {
    const std::string dir = flags.Get("report");
    std::filesystem::create_directories(dir);
    std::string md = absl::StrFormat("# Tuning on %s (%s)\n\nSVM features: %s. %d robots (%d per neighbourhood type, seed %d), %d-fold cross-validation; "
                                     "grid omega_1 {%s} x sigma {%s}; k-NN K {%s}. %.0f s. `%s`\n\n",
                                     flags.Get("data"), ScenarioName(scenario), FeatureSetName(features.options().set), nr, *per_type, *seed, nf,
                                     absl::StrJoin(*omegas, ","), absl::StrJoin(*sigmas, ","), absl::StrJoin(*ks, ","), seconds, CommandLine());
    md += "| NT | case I omega_1 | sigma | TPR | TNR | BA | TPR >= 0.75 | case II omega_1 | sigma | TPR | TNR | BA | TPR >= 0.80 |\n";
    md += "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (const auto& [nt, g] : grid) {
      bool m = false;
      const GridPoint* p1 = Pick(g, 0.75, m);
      const GridPoint* p2 = Pick(g, 0.80, m);
      md += absl::StrFormat("| %d | %.3g | %.3g | %s | %s | %s | %s | %.3g | %.3g | %s | %s | %s | %s |\n", nt, p1->omega1, p1->sigma,
                            Cell(p1->metrics.tpr), Cell(p1->metrics.tnr), Cell(p1->metrics.ba), met1[nt] ? "yes" : "no",
                            p2->omega1, p2->sigma, Cell(p2->metrics.tpr), Cell(p2->metrics.tnr), Cell(p2->metrics.ba), met2[nt] ? "yes" : "no");
    }
    md += absl::StrFormat("\nk-NN: K = %d (BA %s); BA by K:", knn_k, Cell(knn_ba[best_k]));
    for (size_t ki = 0; ki < ks->size(); ++ki) md += absl::StrFormat(" %g: %s;", (*ks)[ki], Cell(knn_ba[ki]));
    md += "\n\n## Sweeps (all sampled robots; the other parameter at its case I value, NT6's)\n\n";
    // Sweeps over sigma and omega at NT6's (or the largest NT's) case I point, pooled over NTs.
    const int nt_ref = grid.rbegin()->first;
    const Hyper ref = case1[nt_ref];
    std::vector<std::vector<double>> by_sigma, by_omega;
    for (size_t si = 0; si < ns; ++si) {
      for (const GridPoint& g : grid[nt_ref]) {
        if (g.omega1 == ref.omega1 && g.sigma == (*sigmas)[si]) by_sigma.push_back({g.sigma, g.metrics.tpr, g.metrics.tnr, g.metrics.ba, g.metrics.precision, g.metrics.f1});
      }
    }
    for (size_t wi = 0; wi < nw; ++wi) {
      for (const GridPoint& g : grid[nt_ref]) {
        if (g.sigma == ref.sigma && g.omega1 == (*omegas)[wi]) by_omega.push_back({g.omega1, g.metrics.tpr, g.metrics.tnr, g.metrics.ba, g.metrics.precision, g.metrics.f1});
      }
    }
    (void)WriteDataFile(dir + "/sweep_sigma.dat", "sigma tpr tnr ba precision f1 (NT" + std::to_string(nt_ref) + ")", by_sigma);
    (void)WriteDataFile(dir + "/sweep_omega.dat", "omega1 tpr tnr ba precision f1 (NT" + std::to_string(nt_ref) + ")", by_omega);
    std::vector<std::vector<double>> all;
    for (const auto& [nt, g] : grid) {
      for (const GridPoint& p : g) all.push_back({static_cast<double>(nt), p.omega1, p.sigma, p.metrics.tpr, p.metrics.tnr, p.metrics.ba, p.metrics.precision, p.metrics.f1, p.metrics.auc});
    }
    (void)WriteDataFile(dir + "/grid.dat", "nt omega1 sigma tpr tnr ba precision f1 auc", all);
    bool ok = RunGnuplot(dir + "/sweep_sigma.gp", absl::StrFormat(
        "set terminal pngcairo size 800,600 noenhanced\nset output '%s/sweep_sigma.png'\nset title 'NT%d: TPR, TNR, BA vs sigma (omega_1 = %g)'\n"
        "set xlabel 'sigma'\nset yrange [0:1]\nset grid\nplot '%s/sweep_sigma.dat' u 1:2 w lp t 'TPR', '' u 1:3 w lp t 'TNR', '' u 1:4 w lp lw 2 t 'BA'\n",
        dir, nt_ref, ref.omega1, dir));
    ok = RunGnuplot(dir + "/sweep_omega.gp", absl::StrFormat(
        "set terminal pngcairo size 800,600 noenhanced\nset output '%s/sweep_omega.png'\nset title 'NT%d: TPR, TNR, BA vs omega_1 (sigma = %g)'\n"
        "set xlabel 'omega_1'\nset yrange [0:1]\nset grid\nplot '%s/sweep_omega.dat' u 1:2 w lp t 'TPR', '' u 1:3 w lp t 'TNR', '' u 1:4 w lp lw 2 t 'BA'\n",
        dir, nt_ref, ref.sigma, dir)) && ok;
    ok = RunGnuplot(dir + "/prf_omega.gp", absl::StrFormat(
        "set terminal pngcairo size 800,600 noenhanced\nset output '%s/prf_omega.png'\nset title 'NT%d: precision, recall, F1 vs omega_1 (sigma = %g)'\n"
        "set xlabel 'omega_1'\nset yrange [0:1]\nset grid\nplot '%s/sweep_omega.dat' u 1:5 w lp t 'precision', '' u 1:2 w lp t 'recall (TPR)', '' u 1:6 w lp lw 2 t 'F1'\n",
        dir, nt_ref, ref.sigma, dir)) && ok;
    if (ok) md += "![BA vs sigma](sweep_sigma.png)\n\n![BA vs omega](sweep_omega.png)\n\n![PRF vs omega](prf_omega.png)\n";
    std::ofstream(dir + "/tune.md") << md;
  }
  if (flags.Has("json")) {
    std::printf("%s\n", w.str().c_str());
  } else {
    for (const auto& [nt, h] : case1) {
      std::printf("NT%d: case I omega_1 %g sigma %g%s; case II omega_1 %g sigma %g%s\n", nt, h.omega1, h.sigma,
                  met1[nt] ? "" : " (TPR >= 0.75 not reached: highest TPR)", case2[nt].omega1, case2[nt].sigma,
                  met2[nt] ? "" : " (TPR >= 0.80 not reached)");
    }
    std::printf("k-NN K %d; wrote %s in %.0f s\n", knn_k, flags.Get("out").c_str(), seconds);
  }
  return absl::OkStatus();
}

}  // namespace astroconv::cli
