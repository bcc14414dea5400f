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
#include "core/learn/tuning.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv tune --data FILE [--sample-per-type K] [--folds F] [--omega LIST] [--sigma LIST] "
    "[--knn-k LIST] [--features paper|clearance] --out HYPER.csv [--out-case2 FILE] [--report DIR] "
    "[--json]";

absl::StatusOr<std::vector<double>> NumberList(const Flags& flags, const std::string& name,
                                               const std::string& fallback) {
  std::vector<double> out;
  const std::string text = flags.Get(name, fallback);
  for (absl::string_view part : absl::StrSplit(absl::string_view(text), ',')) {
    double v = 0;
    if (!absl::SimpleAtod(part, &v) || !(v > 0)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("--%s: '%s' is not a positive number", name, std::string(part)));
    }
    out.push_back(v);
  }
  return out;
}

// DIR/tune.md with the picks, the k-NN's BA by K, the sweeps around NT6's (the largest type's)
// case I point, and their data files and figures.
void WriteTuneReport(const std::string& dir, const Flags& flags, const Tuning& tuning,
                     const TuningOptions& options, const std::vector<double>& ks, Scenario scenario,
                     const FeatureBuilder& features, std::int64_t per_type, double seconds) {
  const size_t nr = options.robots.size(), nf = static_cast<size_t>(tuning.folds);
  const size_t nw = options.omegas.size(), ns = options.sigmas.size();
  const HyperTable case1 = tuning.Case1();
  const int knn_k = tuning.knn_k;
  const std::vector<double>& knn_ba = tuning.knn_ba;
  const size_t best_k = tuning.knn_best;
  std::filesystem::create_directories(dir);
  std::string md = absl::StrFormat(
      "# Tuning on %s (%s)\n\nSVM features: %s. %d robots (%d per neighbourhood type, seed %d), "
      "%d-fold cross-validation; "
      "grid omega_1 {%s} x sigma {%s}; k-NN K {%s}. %.0f s. `%s`\n\n",
      flags.Get("data"), ScenarioName(scenario), FeatureSetName(features.options().set), nr,
      per_type, options.seed, nf, absl::StrJoin(options.omegas, ","),
      absl::StrJoin(options.sigmas, ","), absl::StrJoin(ks, ","), seconds, CommandLine());
  md +=
      "| NT | case I omega_1 | sigma | TPR | TNR | BA | TPR >= 0.75 | case II omega_1 | sigma | "
      "TPR | TNR | BA | TPR >= 0.80 |\n";
  md += "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& [nt, t] : tuning.per_type) {
    const GridPoint* p1 = &t.case1;
    const GridPoint* p2 = &t.case2;
    md += absl::StrFormat(
        "| %d | %.3g | %.3g | %s | %s | %s | %s | %.3g | %.3g | %s | %s | %s | %s |\n", nt,
        p1->omega1, p1->sigma, Cell(p1->metrics.tpr), Cell(p1->metrics.tnr), Cell(p1->metrics.ba),
        t.case1_met ? "yes" : "no", p2->omega1, p2->sigma, Cell(p2->metrics.tpr),
        Cell(p2->metrics.tnr), Cell(p2->metrics.ba), t.case2_met ? "yes" : "no");
  }
  md += absl::StrFormat("\nk-NN: K = %d (BA %s); BA by K:", knn_k, Cell(knn_ba[best_k]));
  for (size_t ki = 0; ki < ks.size(); ++ki)
    md += absl::StrFormat(" %g: %s;", ks[ki], Cell(knn_ba[ki]));
  md += "\n\n## Sweeps (all sampled robots; the other parameter at its case I value, NT6's)\n\n";
  // Sweeps over sigma and omega at NT6's (or the largest NT's) case I point, pooled over NTs.
  const int nt_ref = tuning.per_type.rbegin()->first;
  const Hyper ref = case1.For(nt_ref);
  const std::vector<GridPoint>& ref_grid = tuning.per_type.at(nt_ref).grid;
  std::vector<std::vector<double>> by_sigma, by_omega;
  for (size_t si = 0; si < ns; ++si) {
    for (const GridPoint& g : ref_grid) {
      if (g.omega1 == ref.omega1 && g.sigma == options.sigmas[si])
        by_sigma.push_back({g.sigma, g.metrics.tpr, g.metrics.tnr, g.metrics.ba,
                            g.metrics.precision, g.metrics.f1});
    }
  }
  for (size_t wi = 0; wi < nw; ++wi) {
    for (const GridPoint& g : ref_grid) {
      if (g.sigma == ref.sigma && g.omega1 == options.omegas[wi])
        by_omega.push_back({g.omega1, g.metrics.tpr, g.metrics.tnr, g.metrics.ba,
                            g.metrics.precision, g.metrics.f1});
    }
  }
  (void)WriteDataFile(dir + "/sweep_sigma.dat",
                      "sigma tpr tnr ba precision f1 (NT" + std::to_string(nt_ref) + ")", by_sigma);
  (void)WriteDataFile(dir + "/sweep_omega.dat",
                      "omega1 tpr tnr ba precision f1 (NT" + std::to_string(nt_ref) + ")",
                      by_omega);
  std::vector<std::vector<double>> all;
  for (const auto& [nt, t] : tuning.per_type) {
    for (const GridPoint& p : t.grid)
      all.push_back({static_cast<double>(nt), p.omega1, p.sigma, p.metrics.tpr, p.metrics.tnr,
                     p.metrics.ba, p.metrics.precision, p.metrics.f1, p.metrics.auc});
  }
  (void)WriteDataFile(dir + "/grid.dat", "nt omega1 sigma tpr tnr ba precision f1 auc", all);
  bool ok = RunGnuplot(
      dir + "/sweep_sigma.gp",
      absl::StrFormat(
          "set terminal pngcairo size 800,600 noenhanced\nset output '%s/sweep_sigma.png'\nset "
          "title 'NT%d: TPR, TNR, BA vs sigma (omega_1 = %g)'\n"
          "set xlabel 'sigma'\nset yrange [0:1]\nset grid\nplot '%s/sweep_sigma.dat' u 1:2 w lp t "
          "'TPR', '' u 1:3 w lp t 'TNR', '' u 1:4 w lp lw 2 t 'BA'\n",
          dir, nt_ref, ref.omega1, dir));
  ok = RunGnuplot(
           dir + "/sweep_omega.gp",
           absl::StrFormat(
               "set terminal pngcairo size 800,600 noenhanced\nset output "
               "'%s/sweep_omega.png'\nset title 'NT%d: TPR, TNR, BA vs omega_1 (sigma = %g)'\n"
               "set xlabel 'omega_1'\nset yrange [0:1]\nset grid\nplot '%s/sweep_omega.dat' u 1:2 "
               "w lp t 'TPR', '' u 1:3 w lp t 'TNR', '' u 1:4 w lp lw 2 t 'BA'\n",
               dir, nt_ref, ref.sigma, dir)) &&
       ok;
  ok = RunGnuplot(
           dir + "/prf_omega.gp",
           absl::StrFormat(
               "set terminal pngcairo size 800,600 noenhanced\nset output '%s/prf_omega.png'\nset "
               "title 'NT%d: precision, recall, F1 vs omega_1 (sigma = %g)'\n"
               "set xlabel 'omega_1'\nset yrange [0:1]\nset grid\nplot '%s/sweep_omega.dat' u 1:5 "
               "w lp t 'precision', '' u 1:2 w lp t 'recall (TPR)', '' u 1:6 w lp lw 2 t 'F1'\n",
               dir, nt_ref, ref.sigma, dir)) &&
       ok;
  if (ok)
    md +=
        "![BA vs sigma](sweep_sigma.png)\n\n![BA vs omega](sweep_omega.png)\n\n![PRF vs "
        "omega](prf_omega.png)\n";
  std::ofstream(dir + "/tune.md") << md;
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
  if (!flags.Has("data") || !flags.Has("out"))
    return absl::InvalidArgumentError("--data and --out are required");
  auto per_type = flags.Int("sample-per-type", 3, 1, 100000);
  auto folds_n = flags.Int("folds", 5, 2, 100);
  auto seed = flags.UInt64("seed", 1);
  auto threads = ThreadsFromFlags(flags);
  auto omegas = NumberList(flags, "omega", "0.2,0.3,0.45,0.6,0.8,1.0");
  auto sigmas = NumberList(flags, "sigma", "0.7,0.9,1.2,1.6");
  auto ks = NumberList(flags, "knn-k", "11,21,51,101");
  for (const absl::Status& s : {per_type.status(), folds_n.status(), seed.status(),
                                threads.status(), omegas.status(), sigmas.status(), ks.status()}) {
    if (!s.ok()) return s;
  }
  const auto start = std::chrono::steady_clock::now();
  ASTROCONV_ASSIGN_OR_RETURN(auto input, LoadLearningInput(flags));
  const Dataset* data = input.data.get();
  const FocalPlane* plane = input.plane.get();
  const FeatureBuilder& features = *input.features;
  const Scenario scenario = data->header().scenario;
  TuningOptions options;
  options.folds = static_cast<int>(*folds_n);
  options.seed = *seed;
  options.robots = SampleRobotsPerType(*plane, static_cast<int>(*per_type), *seed);
  options.omegas = *omegas;
  options.sigmas = *sigmas;
  for (double k : *ks) options.knn_ks.push_back(static_cast<int>(k));
  SilenceLibsvm();
  ASTROCONV_ASSIGN_OR_RETURN(
      const Tuning tuning,
      Tune(*data, *plane, features, options, ProgressRunner(*threads, !flags.Has("quiet"))));
  const size_t nr = options.robots.size(), nf = static_cast<size_t>(tuning.folds);
  const int knn_k = tuning.knn_k;

  const HyperTable case1 = tuning.Case1(), case2 = tuning.Case2();
  JsonWriter w;
  w.BeginObject()
      .Key("scenario")
      .String(ScenarioName(scenario))
      .Key("robots")
      .Int(static_cast<int64_t>(nr))
      .Key("folds")
      .Int(static_cast<int64_t>(nf));
  w.Key("case1").BeginObject();
  for (const auto& [nt, t] : tuning.per_type) {
    const GridPoint* p1 = &t.case1;
    w.Key(absl::StrFormat("%d", nt))
        .BeginObject()
        .Key("omega1")
        .Double(p1->omega1)
        .Key("sigma")
        .Double(p1->sigma)
        .Key("tpr")
        .Double(p1->metrics.tpr)
        .Key("tnr")
        .Double(p1->metrics.tnr)
        .Key("ba")
        .Double(p1->metrics.ba)
        .Key("tpr_constraint_met")
        .Bool(t.case1_met)
        .EndObject();
  }
  w.EndObject().Key("case2").BeginObject();
  for (const auto& [nt, t] : tuning.per_type) {
    const GridPoint* p2 = &t.case2;
    w.Key(absl::StrFormat("%d", nt))
        .BeginObject()
        .Key("omega1")
        .Double(p2->omega1)
        .Key("sigma")
        .Double(p2->sigma)
        .Key("tpr")
        .Double(p2->metrics.tpr)
        .Key("tnr")
        .Double(p2->metrics.tnr)
        .Key("ba")
        .Double(p2->metrics.ba)
        .Key("tpr_constraint_met")
        .Bool(t.case2_met)
        .EndObject();
  }
  w.EndObject().Key("knn_k").Int(knn_k).Key("knn_ba").Double(tuning.knn_best_ba);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  w.Key("features").String(FeatureSetName(features.options().set));
  w.Key("seconds").Double(seconds).Key("hyper").String(flags.Get("out")).EndObject();
  ASTROCONV_RETURN_IF_ERROR(case1.WriteCsv(flags.Get("out")));
  if (flags.Has("out-case2")) {
    ASTROCONV_RETURN_IF_ERROR(case2.WriteCsv(flags.Get("out-case2")));
  }

  if (flags.Has("report")) {
    WriteTuneReport(flags.Get("report"), flags, tuning, options, *ks, scenario, features, *per_type,
                    seconds);
  }
  if (flags.Has("json")) {
    std::printf("%s\n", w.str().c_str());
  } else {
    for (const auto& [nt, t] : tuning.per_type) {
      std::printf("NT%d: case I omega_1 %g sigma %g%s; case II omega_1 %g sigma %g%s\n", nt,
                  t.case1.omega1, t.case1.sigma,
                  t.case1_met ? "" : " (TPR >= 0.75 not reached: highest TPR)", t.case2.omega1,
                  t.case2.sigma, t.case2_met ? "" : " (TPR >= 0.80 not reached)");
    }
    std::printf("k-NN K %d; wrote %s in %.0f s\n", knn_k, flags.Get("out").c_str(), seconds);
  }
  return absl::OkStatus();
}

}  // namespace astroconv::cli
