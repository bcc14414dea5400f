// astroconv evaluate: k-fold cross-validation of the per-robot SVMs against the weighted k-NN
// baseline on the same folds (paper §3.4, §5), and the swarm convergence rate predicted from
// calibrated probabilities on held-out runs. Writes DIR/report.md with tables and figures.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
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
#include "core/learn/metrics.h"
#include "core/learn/pca.h"
#include "core/learn/svm_training.h"
#include "core/learn/trainer.h"
#include "core/model/calibration.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv evaluate --data FILE --folds 10 [--robots LIST | --sample-per-type K] --report DIR [--features paper|clearance] [--json]";

// The paper's figures for case I, in [0, 1]: Macktoobian et al., JATIS 7(1) 018003 (2021), Table 1
// (constrained: TPR 75.7, TNR 69.4, BA 72.5, precision 91.12, F1 82.68 %) and Table 2 (generalized:
// TPR 75.1, TNR 66.6, BA 70.8, precision 90.3, F1 82.0 %).
struct PaperFigures {
  double tpr, tnr, ba, precision, f1;
};
PaperFigures Paper(Scenario s) {
  return s == Scenario::kConstrained ? PaperFigures{0.757, 0.694, 0.725, 0.9112, 0.8268}
                                     : PaperFigures{0.751, 0.666, 0.708, 0.903, 0.820};
}

struct Pooled {
  std::vector<double> scores;
  std::vector<std::uint8_t> labels;
};

void WriteMetrics(JsonWriter& w, const Metrics& m) {
  w.BeginObject()
      .Key("tpr").Double(m.tpr).Key("tnr").Double(m.tnr).Key("ba").Double(m.ba)
      .Key("precision").Double(m.precision).Key("f1").Double(m.f1).Key("auc").Double(m.auc)
      .EndObject();
}

std::string MetricsRow(const std::string& label, const Metrics& m) {
  return absl::StrFormat("| %s | %s | %s | %s | %s | %s | %s |", label, Cell(m.tpr), Cell(m.tnr), Cell(m.ba),
                         Cell(m.precision), Cell(m.f1), Cell(m.auc));
}

// Subsamples a ROC curve to at most ~400 points for plotting.
std::vector<std::vector<double>> CurveRows(const std::vector<std::pair<double, double>>& c) {
  std::vector<std::vector<double>> rows;
  const size_t step = std::max<size_t>(1, c.size() / 400);
  for (size_t k = 0; k < c.size(); k += step) rows.push_back({c[k].first, c[k].second});
  if (!c.empty()) rows.push_back({c.back().first, c.back().second});
  return rows;
}

}  // namespace

absl::Status EvaluateCommand(const std::vector<std::string>& args) {
  std::vector<FlagSpec> specs = {
      {"data", true, "dataset to evaluate on"},
      {"folds", true, "k of the k-fold cross-validation (default 10)"},
      {"robots", true, "comma-separated robot ids to cross-validate"},
      {"sample-per-type", true, "K: cross-validate K robots of each neighbourhood type (seeded)"},
      {"report", true, "directory for report.md, metrics.json and the figures"},
      {"hyper", true, "SVM hyperparameter CSV (default: the paper's Table 1/2 case I)"},
      {"knn-k", true, "k-NN neighbours (default: the --hyper file's knn_k, else 51)"},
      {"rate-fraction", true, "share of runs held out for the swarm-rate figure, and again for its calibration (default 0.1)"},
      {"no-rate", false, "skip the swarm-rate figure (it trains every robot)"},
      {"seed", true, "seed of the fold shuffle, robot sample and rate split (default 1)"},
  };
  for (FlagSpec& s : FeatureFlagSpecs()) specs.push_back(s);
  for (FlagSpec& s : JobFlagSpecs()) specs.push_back(s);
  Flags flags;
  const std::string cmd = "evaluate";
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on, ParseOrHelp(cmd, kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.Has("data") || !flags.Has("report")) return absl::InvalidArgumentError("--data and --report are required");
  if (flags.Has("robots") && flags.Has("sample-per-type")) return absl::InvalidArgumentError("give --robots or --sample-per-type, not both");
  auto folds_n = flags.Int("folds", 10, 2, 1000);
  auto per_type = flags.Int("sample-per-type", 0, 1, 100000);
  auto knn_k = flags.Int("knn-k", 51, 1, 100000);
  auto rate_fraction = flags.Double("rate-fraction", 0.1, 0.01, 0.4);
  auto seed = flags.UInt64("seed", 1);
  auto threads = ThreadsFromFlags(flags);
  for (const absl::Status& s : {folds_n.status(), per_type.status(), knn_k.status(), rate_fraction.status(), seed.status(), threads.status()}) {
    if (!s.ok()) return s;
  }
  const auto start = std::chrono::steady_clock::now();
  ASTROCONV_ASSIGN_OR_RETURN(auto input, LoadLearningInput(flags));
  const Dataset* data = input.data.get();
  const FocalPlane* plane = input.plane.get();
  const FeatureBuilder& features = *input.features;
  const HyperTable& hyper = input.hyper;
  const Scenario scenario = data->header().scenario;
  if (*folds_n > data->runs()) return absl::InvalidArgumentError("more folds than runs");

  std::vector<int> robots;
  std::string robots_how;
  if (flags.Has("robots")) {
    const std::string list = flags.Get("robots");
    for (absl::string_view part : absl::StrSplit(absl::string_view(list), ',')) {
      int id = 0;
      if (!absl::SimpleAtoi(part, &id) || id < 0 || id >= data->robots()) {
        return absl::InvalidArgumentError(absl::StrFormat("--robots: '%s' is not a robot id in [0, %d]", std::string(part), data->robots() - 1));
      }
      robots.push_back(id);
    }
    std::sort(robots.begin(), robots.end());
    robots.erase(std::unique(robots.begin(), robots.end()), robots.end());
    robots_how = "robots " + flags.Get("robots");
  } else if (flags.Has("sample-per-type")) {
    robots = SampleRobotsPerType(*plane, static_cast<int>(*per_type), *seed);
    robots_how = absl::StrFormat("%d robots of each neighbourhood type (seed %d): %s", *per_type, *seed, absl::StrJoin(robots, ","));
  } else {
    for (int i = 0; i < data->robots(); ++i) robots.push_back(i);
    robots_how = "every robot";
  }
  const std::string dir = flags.Get("report");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return absl::PermissionDeniedError(dir + ": " + ec.message());

  SilenceLibsvm();
  const auto folds = MakeFolds(data->runs(), static_cast<int>(*folds_n), *seed);
  const size_t nf = folds.size();
  const size_t nr = robots.size();
  // Per robot and fold: metrics of the SVM and of the k-NN, and the pooled scores for ROC.
  std::vector<std::vector<Metrics>> svm_m(nr, std::vector<Metrics>(nf)), knn_m(nr, std::vector<Metrics>(nf));
  std::vector<std::vector<Pooled>> svm_scores(nr, std::vector<Pooled>(nf)), knn_scores(nr, std::vector<Pooled>(nf));
  const bool show = !flags.Has("quiet");
  {
    Progress progress("evaluate: SVM folds", static_cast<long>(nr * nf), 0, show);
    ASTROCONV_RETURN_IF_ERROR(ParallelFor(static_cast<int>(nr * nf), *threads, [&](int task) {
      const size_t r = static_cast<size_t>(task) / nf, f = static_cast<size_t>(task) % nf;
      const int robot = robots[r];
      ASTROCONV_ASSIGN_OR_RETURN(FoldResult fold,
                                 SvmFold(*data, features, robot, hyper.For(plane->NeighbourhoodType(robot)), folds, f));
      svm_m[r][f] = fold.metrics;
      svm_scores[r][f] = {std::move(fold.scores), std::move(fold.labels)};
      return absl::OkStatus();
    }, &progress));
  }
  int k_neighbours = static_cast<int>(*knn_k);
  if (!flags.Has("knn-k") && !hyper.empty() && hyper.entries().begin()->second.knn_k > 0) {
    k_neighbours = hyper.entries().begin()->second.knn_k;  // tuned beside the SVM
  }
  const KnnBaseline knn(*plane, KnnParams{k_neighbours, 36.0, 0.5});
  {
    Progress progress("evaluate: k-NN folds", static_cast<long>(nf), 0, show);
    ASTROCONV_RETURN_IF_ERROR(ParallelFor(static_cast<int>(nf), *threads, [&](int fi) {
      const size_t f = static_cast<size_t>(fi);
      std::vector<FoldResult> results = KnnFold(knn, *data, robots, folds, f);
      for (size_t r = 0; r < nr; ++r) {
        knn_m[r][f] = results[r].metrics;
        knn_scores[r][f] = {std::move(results[r].scores), std::move(results[r].labels)};
      }
      return absl::OkStatus();
    }, &progress));
  }
  // Metrics averaged over folds per robot, then over robots (swarm) and per NT.
  std::vector<Metrics> svm_robot(nr), knn_robot(nr);
  std::map<int, std::vector<Metrics>> svm_nt, knn_nt;
  for (size_t r = 0; r < nr; ++r) {
    svm_robot[r] = MeanMetrics(svm_m[r]);
    knn_robot[r] = MeanMetrics(knn_m[r]);
    const int nt = plane->NeighbourhoodType(robots[r]);
    svm_nt[nt].push_back(svm_robot[r]);
    knn_nt[nt].push_back(knn_robot[r]);
  }
  const Metrics svm_swarm = MeanMetrics(svm_robot), knn_swarm = MeanMetrics(knn_robot);
  // With a stratified sample, each NT's mean weighted by its share of the layout's robots
  // estimates the whole swarm's mean (NT6 is 84 % of sdss-v-487).
  auto weighted = [&](const std::map<int, std::vector<Metrics>>& by_nt) {
    const auto counts = plane->NeighbourhoodTypeCounts();
    Metrics out{0, 0, 0, 0, 0, 0};
    double total = 0;
    for (const auto& [nt, v] : by_nt) {
      const Metrics m = MeanMetrics(v);
      const double wgt = counts.count(nt) ? counts.at(nt) : 0;
      for (double Metrics::*f : {&Metrics::tpr, &Metrics::tnr, &Metrics::ba, &Metrics::precision, &Metrics::f1, &Metrics::auc}) out.*f += wgt * m.*f;
      total += wgt;
    }
    for (double Metrics::*f : {&Metrics::tpr, &Metrics::tnr, &Metrics::ba, &Metrics::precision, &Metrics::f1, &Metrics::auc}) out.*f /= total;
    return out;
  };
  const Metrics svm_weighted = weighted(svm_nt), knn_weighted = weighted(knn_nt);

  // Swarm convergence rate: every robot trained on the rest, calibrated on a second held-out
  // part, and the expected converging fraction compared with the simulated one on the test runs.
  double rate_mae = std::numeric_limits<double>::quiet_NaN(), rate_bias = rate_mae;
  SwarmRateAgreement agreement = AgreeSwarmRates({}, {}, 0.0);
  std::vector<std::vector<double>> rate_rows;
  int rate_train = 0, rate_calib = 0, rate_test = 0;
  if (!flags.Has("no-rate")) {
    std::vector<int> rest, test, train, calib;
    SplitRuns(data->runs(), *rate_fraction, *seed + 7919, rest, test);
    std::vector<int> rest_train, rest_calib;
    SplitRuns(static_cast<int>(rest.size()), *rate_fraction / (1.0 - *rate_fraction), *seed + 104729, rest_train, rest_calib);
    for (int k : rest_train) train.push_back(rest[static_cast<size_t>(k)]);
    for (int k : rest_calib) calib.push_back(rest[static_cast<size_t>(k)]);
    rate_train = static_cast<int>(train.size());
    rate_calib = static_cast<int>(calib.size());
    rate_test = static_cast<int>(test.size());
    std::vector<std::vector<double>> prob(static_cast<size_t>(data->robots()));
    Progress progress("evaluate: swarm rate (every robot)", data->robots(), 0, show);
    ASTROCONV_RETURN_IF_ERROR(ParallelFor(data->robots(), *threads, [&](int robot) {
      ASTROCONV_ASSIGN_OR_RETURN(const RobotModel model,
                                 TrainRobot(*data, features, robot, hyper.For(plane->NeighbourhoodType(robot)), train, calib));
      const std::vector<double> dec = Decisions(model, SupportVectorFeatures(model, *data, features), features, *data, test);
      auto& p = prob[static_cast<size_t>(robot)];
      for (double d : dec) p.push_back(model.platt.Probability(d));
      return absl::OkStatus();
    }, &progress));
    std::vector<double> predicted_rates, simulated_rates;
    for (size_t q = 0; q < test.size(); ++q) {
      double predicted = 0.0, simulated = 0.0;
      for (int i = 0; i < data->robots(); ++i) {
        predicted += prob[static_cast<size_t>(i)][q];
        simulated += data->converged(test[q], i) ? 1.0 : 0.0;
      }
      predicted /= data->robots();
      simulated /= data->robots();
      rate_rows.push_back({simulated, predicted});
      predicted_rates.push_back(predicted);
      simulated_rates.push_back(simulated);
    }
    // The constant to beat: the training runs' mean simulated rate.
    double train_mean = 0.0;
    for (int run : train) {
      for (int i = 0; i < data->robots(); ++i) train_mean += data->converged(run, i) ? 1.0 : 0.0;
    }
    train_mean /= static_cast<double>(train.size()) * data->robots();
    agreement = AgreeSwarmRates(predicted_rates, simulated_rates, train_mean);
    rate_mae = agreement.mae_pp;
    rate_bias = agreement.bias_pp;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  // ---- outputs: JSON, data files, figures, report.md
  JsonWriter w;
  w.BeginObject()
      .Key("scenario").String(ScenarioName(scenario))
      .Key("folds").Int(static_cast<int64_t>(nf))
      .Key("robots_evaluated").Int(static_cast<int64_t>(nr))
      .Key("features").String(FeatureSetName(features.options().set));
  w.Key("svm");
  WriteMetrics(w, svm_swarm);
  w.Key("knn");
  WriteMetrics(w, knn_swarm);
  w.Key("rate_mae_pp").Double(rate_mae).Key("rate_bias_pp").Double(rate_bias);
  w.Key("rate_r").Double(agreement.r)
      .Key("rate_r2").Double(agreement.r2)
      .Key("rate_mae_constant_pp").Double(agreement.mae_constant_pp)
      .Key("rate_sd_simulated_pp").Double(agreement.sd_simulated_pp)
      .Key("rate_sd_predicted_pp").Double(agreement.sd_predicted_pp)
      .Key("selection_groups").Int(agreement.groups)
      .Key("selection_gain_pp").Double(agreement.selection_gain_pp)
      .Key("oracle_gain_pp").Double(agreement.oracle_gain_pp);
  w.Key("svm_population_weighted");
  WriteMetrics(w, svm_weighted);
  w.Key("knn_population_weighted");
  WriteMetrics(w, knn_weighted);
  w.Key("per_nt").BeginObject();
  for (const auto& [nt, v] : svm_nt) {
    w.Key(absl::StrFormat("%d", nt)).BeginObject().Key("robots").Int(static_cast<int64_t>(v.size())).Key("svm");
    WriteMetrics(w, MeanMetrics(v));
    w.Key("knn");
    WriteMetrics(w, MeanMetrics(knn_nt[nt]));
    w.EndObject();
  }
  w.EndObject();
  // Each robot's fold means (null where a metric is undefined, e.g. TNR without a non-converged
  // test run), so that reports of robot subsets (deploy/slurm/cv-array) combine exactly.
  w.Key("per_robot").BeginArray();
  for (size_t r = 0; r < nr; ++r) {
    w.BeginObject().Key("robot").Int(robots[r]).Key("nt").Int(plane->NeighbourhoodType(robots[r])).Key("svm");
    WriteMetrics(w, svm_robot[r]);
    w.Key("knn");
    WriteMetrics(w, knn_robot[r]);
    w.EndObject();
  }
  w.EndArray();
  w.Key("knn_k").Int(k_neighbours).Key("runs").Int(data->runs()).Key("data").String(flags.Get("data")).Key("seconds").Double(seconds).EndObject();
  std::ofstream(dir + "/metrics.json") << w.str() << "\n";

  Pooled svm_all, knn_all;
  for (size_t r = 0; r < nr; ++r) {
    for (size_t f = 0; f < nf; ++f) {
      svm_all.scores.insert(svm_all.scores.end(), svm_scores[r][f].scores.begin(), svm_scores[r][f].scores.end());
      svm_all.labels.insert(svm_all.labels.end(), svm_scores[r][f].labels.begin(), svm_scores[r][f].labels.end());
      knn_all.scores.insert(knn_all.scores.end(), knn_scores[r][f].scores.begin(), knn_scores[r][f].scores.end());
      knn_all.labels.insert(knn_all.labels.end(), knn_scores[r][f].labels.begin(), knn_scores[r][f].labels.end());
    }
  }
  (void)WriteDataFile(dir + "/roc_svm.dat", "false_positive_rate true_positive_rate (pooled held-out decisions)", CurveRows(RocCurve(svm_all.scores, svm_all.labels)));
  (void)WriteDataFile(dir + "/roc_knn.dat", "false_positive_rate true_positive_rate (pooled held-out k-NN probabilities)", CurveRows(RocCurve(knn_all.scores, knn_all.labels)));
  std::vector<std::vector<double>> nt_rows;
  for (const auto& [nt, v] : svm_nt) {
    const Metrics s = MeanMetrics(v), k = MeanMetrics(knn_nt[nt]);
    nt_rows.push_back({static_cast<double>(nt), s.tpr, s.tnr, s.ba, k.tpr, k.tnr, k.ba});
  }
  (void)WriteDataFile(dir + "/per_nt.dat", "nt svm_tpr svm_tnr svm_ba knn_tpr knn_tnr knn_ba", nt_rows);
  if (!rate_rows.empty()) (void)WriteDataFile(dir + "/rate.dat", "simulated_rate predicted_rate (held-out runs)", rate_rows);
  bool figures = RunGnuplot(dir + "/roc.gp", absl::StrFormat(
      "set terminal pngcairo size 900,700 noenhanced\nset output '%s/roc.png'\n"
      "set title 'ROC, %s, %d robots x %d folds (pooled held-out scores)'\nset xlabel 'false positive rate (1 - TNR)'\nset ylabel 'true positive rate'\n"
      "set key bottom right\nset grid\nplot '%s/roc_svm.dat' w l lw 2 t 'SVM (AUC %.3f)', '%s/roc_knn.dat' w l lw 2 t 'weighted k-NN (AUC %.3f)', x w l dt 2 lc 'grey' t ''\n",
      dir, ScenarioName(scenario), nr, nf, dir, RocAuc(svm_all.scores, svm_all.labels), dir, RocAuc(knn_all.scores, knn_all.labels)));
  figures = RunGnuplot(dir + "/per_nt.gp", absl::StrFormat(
      "set terminal pngcairo size 900,600 noenhanced\nset output '%s/per_nt.png'\nset title 'TPR, TNR, BA per neighbourhood type (%s)'\n"
      "set style data histogram\nset style histogram cluster gap 1\nset style fill solid 0.8 border -1\nset yrange [0:1]\nset grid y\nset key outside right\n"
      "set xlabel 'neighbourhood type'\nplot '%s/per_nt.dat' u 2:xtic(sprintf('NT%%d',$1)) t 'SVM TPR', '' u 3 t 'SVM TNR', '' u 4 t 'SVM BA', '' u 5 t 'k-NN TPR', '' u 6 t 'k-NN TNR', '' u 7 t 'k-NN BA'\n",
      dir, ScenarioName(scenario), dir)) && figures;
  if (!rate_rows.empty()) {
    figures = RunGnuplot(dir + "/rate.gp", absl::StrFormat(
        "set terminal pngcairo size 800,700 noenhanced\nset output '%s/rate.png'\nset title 'Swarm convergence rate on %d held-out runs: MAE %.2f pp, bias %+.2f pp, r %.2f'\n"
        "set xlabel 'simulated converged fraction'\nset ylabel 'predicted (mean calibrated probability)'\nset grid\nset size square\n"
        "plot '%s/rate.dat' u 1:2 w p pt 7 ps 0.6 t 'held-out runs', x w l dt 2 lc 'grey' t 'y = x'\n",
        dir, rate_test, rate_mae, rate_bias, agreement.r, dir)) && figures;
  }

  // The paper's argument for scaling parity (§4.2): the explained variance of the features of
  // one robot (of the evaluated robots, the first of the largest NT) with parity encoded as
  // (-1, +1) and as the configured (-0.5, +0.5).
  std::string pca_md;
  if (scenario == Scenario::kGeneralized) {
    int robot = robots.front();
    for (int r : robots) {
      if (plane->NeighbourhoodType(r) > plane->NeighbourhoodType(robot)) robot = r;
    }
    std::vector<int> all(static_cast<size_t>(data->runs()));
    for (int k = 0; k < data->runs(); ++k) all[static_cast<size_t>(k)] = k;
    const std::vector<double> raw = RobotRows(*data, features, robot, all);
    const FeatureScaling scaling = features.FitScaling(robot, raw);
    const size_t d = static_cast<size_t>(features.Dimension(robot));
    std::vector<std::vector<double>> ratios;
    for (ParityEncoding enc : {ParityEncoding{-1.0, 1.0}, features.encoding()}) {
      const FeatureBuilder fb(*plane, true, enc);
      std::vector<double> rows = raw;
      for (size_t k = 0; k < all.size(); ++k) fb.Scale(robot, scaling, &rows[k * d]);
      ratios.push_back(ExplainedVarianceRatios(rows, static_cast<int>(d)));
    }
    std::vector<std::vector<double>> pca_rows;
    for (size_t c = 0; c < d; ++c) pca_rows.push_back({static_cast<double>(c + 1), ratios[0][c], ratios[1][c]});
    (void)WriteDataFile(dir + "/pca.dat", "component ratio_parity_pm1 ratio_parity_pm0.5", pca_rows);
    const bool pca_png = RunGnuplot(dir + "/pca.gp", absl::StrFormat(
        "set terminal pngcairo size 900,600 noenhanced\nset output '%s/pca.png'\nset title 'Explained variance per principal component, robot %d (NT%d)'\n"
        "set style data histogram\nset style histogram cluster gap 1\nset style fill solid 0.8 border -1\nset grid y\nset xlabel 'principal component'\n"
        "plot '%s/pca.dat' u 2:xtic(1) t 'parity as -1/+1', '' u 3 t 'parity as -0.5/+0.5'\n", dir, robot, plane->NeighbourhoodType(robot), dir));
    const size_t parities = d / 3;
    double top_before = 0, top_after = 0;
    for (size_t c = 0; c < parities; ++c) {
      top_before += ratios[0][c];
      top_after += ratios[1][c];
    }
    pca_md = absl::StrFormat(
        "\n## Parity scaling: explained variance\n\nRobot %d (NT%d), all %d runs, coordinates scaled to [-1, 1]. "
        "With parity encoded as -1/+1 its %d parity features (variance 1 each, more than any coordinate scaled to [-1, 1]) take the leading "
        "components: the first %d explain %.1f %% of the variance; encoded as -0.5/+0.5 (variance 1/4), the first %d explain %.1f %%.\n\n"
        "| component | parity -1/+1 | parity -0.5/+0.5 |\n| --- | --- | --- |\n",
        robot, plane->NeighbourhoodType(robot), data->runs(), parities, parities, 100 * top_before, parities, 100 * top_after);
    for (size_t c = 0; c < std::min<size_t>(d, 10); ++c) pca_md += absl::StrFormat("| %d | %.3f | %.3f |\n", c + 1, ratios[0][c], ratios[1][c]);
    if (pca_png) pca_md += "\n![PCA](pca.png)\n";
  }

  const PaperFigures paper = Paper(scenario);
  std::string md = absl::StrFormat("# Evaluation: %s, %s scenario\n\n", flags.Get("data"), ScenarioName(scenario));
  md += absl::StrFormat("SVM features: **%s**%s; the k-NN always uses the targets only, as its authors' (Macktoobian et al., IEEE T-ASE).\n\n",
                        FeatureSetName(features.options().set),
                        features.options().set == FeatureSet::kClearance
                            ? absl::StrFormat(" (the paper's, plus target-pose clearances clipped to %.2f mm)",
                                              features.options().clearance_clip_mm)
                            : std::string(" (the paper's eq. cons / eq. gen)"));
  md += absl::StrFormat("%d runs x %d robots; %d-fold cross-validation (seeded shuffle, seed %d, contiguous folds); "
                        "cross-validated: %s. Made by `%s` in %.0f s.\n\n",
                        data->runs(), data->robots(), nf, *seed, robots_how, CommandLine(), seconds);
  md += "## Swarm averages (fold means per robot, then the mean over robots)\n\n";
  md += "| predictor | TPR | TNR | BA | precision | F1 | ROC AUC |\n| --- | --- | --- | --- | --- | --- | --- |\n";
  md += MetricsRow("SVM (this data)", svm_swarm) + "\n";
  md += MetricsRow("weighted k-NN (this data, same folds)", knn_swarm) + "\n";
  if (robots.size() != static_cast<size_t>(data->robots())) {
    md += MetricsRow("SVM, NT means weighted by the layout's NT counts", svm_weighted) + "\n";
    md += MetricsRow("k-NN, NT means weighted by the layout's NT counts", knn_weighted) + "\n";
  }
  md += absl::StrFormat("| paper, %s, case I | %.3f | %.3f | %.3f | %.3f | %.3f | — |\n\n",
                        scenario == Scenario::kConstrained ? "Table 1" : "Table 2", paper.tpr, paper.tnr, paper.ba, paper.precision, paper.f1);
  md += absl::StrFormat("SVM minus k-NN balanced accuracy: %+.1f points (k-NN with K = %d).\n\n", 100.0 * (svm_swarm.ba - knn_swarm.ba), k_neighbours);
  // The goals for this scenario, met or not, with the figure.
  const double ba_goal = scenario == Scenario::kConstrained ? 0.725 : 0.708;
  md += absl::StrFormat("Goals: BA >= %.3f: %s (%.3f). ", ba_goal, svm_swarm.ba >= ba_goal ? "met" : "**not met**", svm_swarm.ba);
  if (scenario == Scenario::kConstrained) {
    const double margin = 100.0 * (svm_swarm.ba - knn_swarm.ba);
    md += absl::StrFormat("At least 3 points above k-NN: %s (%+.1f). ", margin >= 3.0 ? "met" : "**not met**", margin);
  }
  if (!flags.Has("no-rate")) {
    const bool rate_ok = rate_mae <= 2.0 && std::abs(rate_bias) <= 0.5;
    md += absl::StrFormat("Swarm rate MAE <= 2 pp and |bias| <= 0.5 pp: %s.", rate_ok ? "met" : "**not met**");
  }
  md += "\n\n";
  md += "## Per neighbourhood type (the paper's table layout)\n\n";
  md += "| NT | robots | omega_1 | sigma | SVM TPR | SVM TNR | SVM BA | SVM precision | SVM F1 | k-NN TPR | k-NN TNR | k-NN BA |\n";
  md += "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& [nt, v] : svm_nt) {
    const Metrics s = MeanMetrics(v), k = MeanMetrics(knn_nt[nt]);
    const Hyper h = hyper.For(nt);
    md += absl::StrFormat("| %d | %d | %.3f | %.2f | %s | %s | %s | %s | %s | %s | %s | %s |\n", nt, v.size(), h.omega1, h.sigma,
                          Cell(s.tpr), Cell(s.tnr), Cell(s.ba), Cell(s.precision), Cell(s.f1), Cell(k.tpr), Cell(k.tnr), Cell(k.ba));
  }
  md += "\n## Swarm convergence rate\n\n";
  if (rate_rows.empty()) {
    md += "Not computed (--no-rate).\n";
  } else {
    md += absl::StrFormat("Every robot trained on %d runs, its Platt sigmoid fitted on %d other runs, and on %d further held-out runs the "
                          "predicted rate (the mean of the 487 calibrated probabilities) compared with the simulated converged fraction: "
                          "**MAE %.2f percentage points, bias %+.2f**.\n",
                          rate_train, rate_calib, rate_test, rate_mae, rate_bias);
    // How well the rate follows the simulation from run to run: what a planner steers by.
    const SwarmRateAgreement& a = agreement;
    md += "\nHow the predicted rate follows the simulated one from run to run (what a planner that ranks "
          "assignments by it needs):\n\n| measure | figure |\n| --- | --- |\n";
    md += absl::StrFormat("| Pearson r (r^2), predicted vs simulated | %s (%s) |\n", Cell(a.r), Cell(a.r2));
    md += absl::StrFormat("| MAE of the prediction / of a constant (the training runs' mean) | %.2f / %.2f pp |\n", a.mae_pp,
                          a.mae_constant_pp);
    md += absl::StrFormat("| spread (sd) of the simulated / predicted rate | %.2f / %.2f pp |\n", a.sd_simulated_pp,
                          a.sd_predicted_pp);
    if (a.groups > 0) {
      md += absl::StrFormat("| best of 16 runs picked by prediction / by simulation: gain over the group mean (%d groups) | "
                            "%+.2f / %+.2f pp |\n", a.groups, a.selection_gain_pp, a.oracle_gain_pp);
    } else {
      md += "| best of 16 runs picked by prediction / by simulation | fewer than 16 held-out runs |\n";
    }
  }
  md += "\n## Figures\n\n";
  if (figures) {
    md += "![ROC](roc.png)\n\n![per NT](per_nt.png)\n\n";
    if (!rate_rows.empty()) md += "![rate](rate.png)\n";
  } else {
    md += "gnuplot was not available: the data files (`roc_svm.dat`, `roc_knn.dat`, `per_nt.dat`, `rate.dat`) are in this directory.\n";
  }
  md += pca_md;
  std::ofstream(dir + "/report.md") << md;

  if (flags.Has("json")) {
    std::printf("%s\n", w.str().c_str());
  } else {
    std::printf("%s", md.c_str());
  }
  return absl::OkStatus();
}

}  // namespace astroconv::cli
