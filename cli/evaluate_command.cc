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
#include "core/learn/evaluation.h"
#include "core/learn/knn.h"
#include "core/learn/metrics.h"
#include "core/learn/pca.h"
#include "core/learn/svm_training.h"
#include "core/learn/trainer.h"
#include "core/model/calibration.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv evaluate --data FILE --folds 10 [--robots LIST | --sample-per-type K] --report DIR "
    "[--features paper|clearance] [--json]";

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

void WriteMetrics(JsonWriter& w, const Metrics& m) {
  w.BeginObject()
      .Key("tpr")
      .Double(m.tpr)
      .Key("tnr")
      .Double(m.tnr)
      .Key("ba")
      .Double(m.ba)
      .Key("precision")
      .Double(m.precision)
      .Key("f1")
      .Double(m.f1)
      .Key("auc")
      .Double(m.auc)
      .EndObject();
}

std::string MetricsRow(const std::string& label, const Metrics& m) {
  return absl::StrFormat("| %s | %s | %s | %s | %s | %s | %s |", label, Cell(m.tpr), Cell(m.tnr),
                         Cell(m.ba), Cell(m.precision), Cell(m.f1), Cell(m.auc));
}

// Subsamples a ROC curve to at most ~400 points for plotting.
std::vector<std::vector<double>> CurveRows(const std::vector<std::pair<double, double>>& c) {
  std::vector<std::vector<double>> rows;
  const size_t step = std::max<size_t>(1, c.size() / 400);
  for (size_t k = 0; k < c.size(); k += step) rows.push_back({c[k].first, c[k].second});
  if (!c.empty()) rows.push_back({c.back().first, c.back().second});
  return rows;
}

// What the report says besides the evaluation: where the data came from and how it was run.
struct Report {
  std::string data_path;
  std::string dir;
  Scenario scenario;
  FeatureOptions features;
  const FocalPlane& plane;
  const Dataset& data;
  std::string robots_how;
  std::uint64_t seed;
  double seconds;
};

// The swarm rate's error (NaN without the swarm rate), and its agreement.
double RateMae(const Evaluation& e) {
  return e.rate ? e.rate->agreement.mae_pp : std::numeric_limits<double>::quiet_NaN();
}
double RateBias(const Evaluation& e) {
  return e.rate ? e.rate->agreement.bias_pp : std::numeric_limits<double>::quiet_NaN();
}
SwarmRateAgreement Agreement(const Evaluation& e) {
  return e.rate ? e.rate->agreement : AgreeSwarmRates({}, {}, 0.0);
}

// metrics.json (docs/LEARNING.md).
std::string MetricsJson(const Report& rep, const Evaluation& e) {
  const SwarmRateAgreement agreement = Agreement(e);
  JsonWriter w;
  w.BeginObject()
      .Key("scenario")
      .String(ScenarioName(rep.scenario))
      .Key("folds")
      .Int(e.folds)
      .Key("robots_evaluated")
      .Int(static_cast<int64_t>(e.robots.size()))
      .Key("features")
      .String(FeatureSetName(rep.features.set));
  w.Key("svm");
  WriteMetrics(w, e.svm_swarm);
  w.Key("knn");
  WriteMetrics(w, e.knn_swarm);
  w.Key("rate_mae_pp").Double(RateMae(e)).Key("rate_bias_pp").Double(RateBias(e));
  w.Key("rate_r")
      .Double(agreement.r)
      .Key("rate_r2")
      .Double(agreement.r2)
      .Key("rate_mae_constant_pp")
      .Double(agreement.mae_constant_pp)
      .Key("rate_sd_simulated_pp")
      .Double(agreement.sd_simulated_pp)
      .Key("rate_sd_predicted_pp")
      .Double(agreement.sd_predicted_pp)
      .Key("selection_groups")
      .Int(agreement.groups)
      .Key("selection_gain_pp")
      .Double(agreement.selection_gain_pp)
      .Key("oracle_gain_pp")
      .Double(agreement.oracle_gain_pp);
  w.Key("svm_population_weighted");
  WriteMetrics(w, e.svm_weighted);
  w.Key("knn_population_weighted");
  WriteMetrics(w, e.knn_weighted);
  w.Key("per_nt").BeginObject();
  for (const auto& [nt, t] : e.per_type) {
    w.Key(absl::StrFormat("%d", nt)).BeginObject().Key("robots").Int(t.robots).Key("svm");
    WriteMetrics(w, t.svm);
    w.Key("knn");
    WriteMetrics(w, t.knn);
    w.EndObject();
  }
  w.EndObject();
  // Each robot's fold means (null where a metric is undefined, e.g. TNR without a non-converged
  // test run), so that reports of robot subsets (deploy/slurm/cv-array) combine exactly.
  w.Key("per_robot").BeginArray();
  for (const RobotEvaluation& r : e.robots) {
    w.BeginObject().Key("robot").Int(r.robot).Key("nt").Int(r.nt).Key("svm");
    WriteMetrics(w, r.svm);
    w.Key("knn");
    WriteMetrics(w, r.knn);
    w.EndObject();
  }
  w.EndArray();
  w.Key("knn_k")
      .Int(e.knn_k)
      .Key("runs")
      .Int(rep.data.runs())
      .Key("data")
      .String(rep.data_path)
      .Key("seconds")
      .Double(rep.seconds)
      .EndObject();
  return w.str();
}

// The data files and, with gnuplot, the figures; false when a figure could not be drawn.
bool WriteFigures(const Report& rep, const Evaluation& e) {
  const std::string& dir = rep.dir;
  (void)WriteDataFile(dir + "/roc_svm.dat",
                      "false_positive_rate true_positive_rate (pooled held-out decisions)",
                      CurveRows(RocCurve(e.svm_pooled.scores, e.svm_pooled.labels)));
  (void)WriteDataFile(dir + "/roc_knn.dat",
                      "false_positive_rate true_positive_rate (pooled held-out k-NN probabilities)",
                      CurveRows(RocCurve(e.knn_pooled.scores, e.knn_pooled.labels)));
  std::vector<std::vector<double>> nt_rows;
  for (const auto& [nt, t] : e.per_type) {
    nt_rows.push_back(
        {static_cast<double>(nt), t.svm.tpr, t.svm.tnr, t.svm.ba, t.knn.tpr, t.knn.tnr, t.knn.ba});
  }
  (void)WriteDataFile(dir + "/per_nt.dat", "nt svm_tpr svm_tnr svm_ba knn_tpr knn_tnr knn_ba",
                      nt_rows);
  std::vector<std::vector<double>> rate_rows;
  if (e.rate) {
    for (size_t q = 0; q < e.rate->simulated.size(); ++q)
      rate_rows.push_back({e.rate->simulated[q], e.rate->predicted[q]});
  }
  if (!rate_rows.empty())
    (void)WriteDataFile(dir + "/rate.dat", "simulated_rate predicted_rate (held-out runs)",
                        rate_rows);
  bool figures = RunGnuplot(
      dir + "/roc.gp",
      absl::StrFormat(
          "set terminal pngcairo size 900,700 noenhanced\nset output '%s/roc.png'\n"
          "set title 'ROC, %s, %d robots x %d folds (pooled held-out scores)'\nset xlabel 'false "
          "positive rate (1 - TNR)'\nset ylabel 'true positive rate'\n"
          "set key bottom right\nset grid\nplot '%s/roc_svm.dat' w l lw 2 t 'SVM (AUC %.3f)', "
          "'%s/roc_knn.dat' w l lw 2 t 'weighted k-NN (AUC %.3f)', x w l dt 2 lc 'grey' t ''\n",
          dir, ScenarioName(rep.scenario), e.robots.size(), e.folds, dir,
          RocAuc(e.svm_pooled.scores, e.svm_pooled.labels), dir,
          RocAuc(e.knn_pooled.scores, e.knn_pooled.labels)));
  figures =
      RunGnuplot(dir + "/per_nt.gp",
                 absl::StrFormat(
                     "set terminal pngcairo size 900,600 noenhanced\nset output "
                     "'%s/per_nt.png'\nset title 'TPR, TNR, BA per neighbourhood type (%s)'\n"
                     "set style data histogram\nset style histogram cluster gap 1\nset style fill "
                     "solid 0.8 border -1\nset yrange [0:1]\nset grid y\nset key outside right\n"
                     "set xlabel 'neighbourhood type'\nplot '%s/per_nt.dat' u "
                     "2:xtic(sprintf('NT%%d',$1)) t 'SVM TPR', '' u 3 t 'SVM TNR', '' u 4 t 'SVM "
                     "BA', '' u 5 t 'k-NN TPR', '' u 6 t 'k-NN TNR', '' u 7 t 'k-NN BA'\n",
                     dir, ScenarioName(rep.scenario), dir)) &&
      figures;
  if (!rate_rows.empty()) {
    figures = RunGnuplot(
                  dir + "/rate.gp",
                  absl::StrFormat(
                      "set terminal pngcairo size 800,700 noenhanced\nset output "
                      "'%s/rate.png'\nset title 'Swarm convergence rate on %d held-out runs: MAE "
                      "%.2f pp, bias %+.2f pp, r %.2f'\n"
                      "set xlabel 'simulated converged fraction'\nset ylabel 'predicted (mean "
                      "calibrated probability)'\nset grid\nset size square\n"
                      "plot '%s/rate.dat' u 1:2 w p pt 7 ps 0.6 t 'held-out runs', x w l dt 2 lc "
                      "'grey' t 'y = x'\n",
                      dir, e.rate->test_runs, RateMae(e), RateBias(e), e.rate->agreement.r, dir)) &&
              figures;
  }
  return figures;
}

// The parity-scaling section of the report (generalized datasets), with its data file and figure.
std::string PcaSection(const Report& rep, const ParityPca& pca) {
  const std::string& dir = rep.dir;
  const size_t d = pca.ratios_pm1.size();
  std::vector<std::vector<double>> pca_rows;
  for (size_t c = 0; c < d; ++c)
    pca_rows.push_back({static_cast<double>(c + 1), pca.ratios_pm1[c], pca.ratios_configured[c]});
  (void)WriteDataFile(dir + "/pca.dat", "component ratio_parity_pm1 ratio_parity_pm0.5", pca_rows);
  const int nt = rep.plane.NeighbourhoodType(pca.robot);
  const bool pca_png = RunGnuplot(
      dir + "/pca.gp",
      absl::StrFormat(
          "set terminal pngcairo size 900,600 noenhanced\nset output '%s/pca.png'\nset title "
          "'Explained variance per principal component, robot %d (NT%d)'\n"
          "set style data histogram\nset style histogram cluster gap 1\nset style fill solid 0.8 "
          "border -1\nset grid y\nset xlabel 'principal component'\n"
          "plot '%s/pca.dat' u 2:xtic(1) t 'parity as -1/+1', '' u 3 t 'parity as -0.5/+0.5'\n",
          dir, pca.robot, nt, dir));
  const size_t parities = static_cast<size_t>(pca.parities);
  double top_before = 0, top_after = 0;
  for (size_t c = 0; c < parities; ++c) {
    top_before += pca.ratios_pm1[c];
    top_after += pca.ratios_configured[c];
  }
  std::string md = absl::StrFormat(
      "\n## Parity scaling: explained variance\n\nRobot %d (NT%d), all %d runs, coordinates scaled "
      "to [-1, 1]. "
      "With parity encoded as -1/+1 its %d parity features (variance 1 each, more than any "
      "coordinate scaled to [-1, 1]) take the leading "
      "components: the first %d explain %.1f %% of the variance; encoded as -0.5/+0.5 (variance "
      "1/4), the first %d explain %.1f %%.\n\n"
      "| component | parity -1/+1 | parity -0.5/+0.5 |\n| --- | --- | --- |\n",
      pca.robot, nt, rep.data.runs(), parities, parities, 100 * top_before, parities,
      100 * top_after);
  for (size_t c = 0; c < std::min<size_t>(d, 10); ++c) {
    md += absl::StrFormat("| %d | %.3f | %.3f |\n", c + 1, pca.ratios_pm1[c],
                          pca.ratios_configured[c]);
  }
  if (pca_png) md += "\n![PCA](pca.png)\n";
  return md;
}

// report.md, but for the parity-scaling section.
std::string ReportMarkdown(const Report& rep, const Evaluation& e, const HyperTable& hyper,
                           bool figures) {
  const PaperFigures paper = Paper(rep.scenario);
  std::string md = absl::StrFormat("# Evaluation: %s, %s scenario\n\n", rep.data_path,
                                   ScenarioName(rep.scenario));
  md += absl::StrFormat(
      "SVM features: **%s**%s; the k-NN always uses the targets only, as its authors' (Macktoobian "
      "et al., IEEE T-ASE).\n\n",
      FeatureSetName(rep.features.set),
      rep.features.set == FeatureSet::kClearance
          ? absl::StrFormat(" (the paper's, plus target-pose clearances clipped to %.2f mm)",
                            rep.features.clearance_clip_mm)
      : HasApproachFeatures(rep.features.set)
          ? absl::StrFormat(" (the paper's, plus the closest approaches along the free paths%s "
                            "clipped to [%.1f, %.2f] mm)",
                            HasRingFeatures(rep.features.set) ? " and the second ring's" : "",
                            kApproachFloorMm, rep.features.clearance_clip_mm)
      : IsStacked(rep.features.set)
          ? absl::StrFormat(" (one feature: the logit of a pooled MLP of every robot, pool %s)",
                            rep.features.stack ? rep.features.stack->pool_checksum : "?")
          : std::string(" (the paper's eq. cons / eq. gen)"));
  md += absl::StrFormat(
      "%d runs x %d robots; %d-fold cross-validation (seeded shuffle, seed %d, contiguous folds); "
      "cross-validated: %s. Made by `%s` in %.0f s.\n\n",
      rep.data.runs(), rep.data.robots(), e.folds, rep.seed, rep.robots_how, CommandLine(),
      rep.seconds);
  md += "## Swarm averages (fold means per robot, then the mean over robots)\n\n";
  md +=
      "| predictor | TPR | TNR | BA | precision | F1 | ROC AUC |\n| --- | --- | --- | --- | --- | "
      "--- | --- |\n";
  md += MetricsRow("SVM (this data)", e.svm_swarm) + "\n";
  md += MetricsRow("weighted k-NN (this data, same folds)", e.knn_swarm) + "\n";
  if (e.robots.size() != static_cast<size_t>(rep.data.robots())) {
    md += MetricsRow("SVM, NT means weighted by the layout's NT counts", e.svm_weighted) + "\n";
    md += MetricsRow("k-NN, NT means weighted by the layout's NT counts", e.knn_weighted) + "\n";
  }
  md += absl::StrFormat("| paper, %s, case I | %.3f | %.3f | %.3f | %.3f | %.3f | — |\n\n",
                        rep.scenario == Scenario::kConstrained ? "Table 1" : "Table 2", paper.tpr,
                        paper.tnr, paper.ba, paper.precision, paper.f1);
  md += absl::StrFormat("SVM minus k-NN balanced accuracy: %+.1f points (k-NN with K = %d).\n\n",
                        100.0 * (e.svm_swarm.ba - e.knn_swarm.ba), e.knn_k);
  // The goals for this scenario, met or not, with the figure.
  const double ba_goal = rep.scenario == Scenario::kConstrained ? 0.725 : 0.708;
  md += absl::StrFormat("Goals: BA >= %.3f: %s (%.3f). ", ba_goal,
                        e.svm_swarm.ba >= ba_goal ? "met" : "**not met**", e.svm_swarm.ba);
  if (rep.scenario == Scenario::kConstrained) {
    const double margin = 100.0 * (e.svm_swarm.ba - e.knn_swarm.ba);
    md += absl::StrFormat("At least 3 points above k-NN: %s (%+.1f). ",
                          margin >= 3.0 ? "met" : "**not met**", margin);
  }
  if (e.rate) {
    const bool rate_ok = RateMae(e) <= 2.0 && std::abs(RateBias(e)) <= 0.5;
    md += absl::StrFormat("Swarm rate MAE <= 2 pp and |bias| <= 0.5 pp: %s.",
                          rate_ok ? "met" : "**not met**");
  }
  md += "\n\n";
  md += "## Per neighbourhood type (the paper's table layout)\n\n";
  md +=
      "| NT | robots | omega_1 | sigma | SVM TPR | SVM TNR | SVM BA | SVM precision | SVM F1 | "
      "k-NN TPR | k-NN TNR | k-NN BA |\n";
  md += "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& [nt, t] : e.per_type) {
    const Metrics& s = t.svm;
    const Metrics& k = t.knn;
    const Hyper h = hyper.For(nt);
    md += absl::StrFormat("| %d | %d | %.3f | %.2f | %s | %s | %s | %s | %s | %s | %s | %s |\n", nt,
                          t.robots, h.omega1, h.sigma, Cell(s.tpr), Cell(s.tnr), Cell(s.ba),
                          Cell(s.precision), Cell(s.f1), Cell(k.tpr), Cell(k.tnr), Cell(k.ba));
  }
  md += "\n## Swarm convergence rate\n\n";
  if (!e.rate) {
    md += "Not computed (--no-rate).\n";
  } else {
    md += absl::StrFormat(
        "Every robot trained on %d runs, its Platt sigmoid fitted on %d other runs, and on %d "
        "further held-out runs the "
        "predicted rate (the mean of the 487 calibrated probabilities) compared with the simulated "
        "converged fraction: "
        "**MAE %.2f percentage points, bias %+.2f**.\n",
        e.rate->train_runs, e.rate->calibration_runs, e.rate->test_runs, RateMae(e), RateBias(e));
    // How well the rate follows the simulation from run to run: what a planner steers by.
    const SwarmRateAgreement& a = e.rate->agreement;
    md +=
        "\nHow the predicted rate follows the simulated one from run to run (what a planner that "
        "ranks "
        "assignments by it needs):\n\n| measure | figure |\n| --- | --- |\n";
    md += absl::StrFormat("| Pearson r (r^2), predicted vs simulated | %s (%s) |\n", Cell(a.r),
                          Cell(a.r2));
    md += absl::StrFormat(
        "| MAE of the prediction / of a constant (the training runs' mean) | %.2f / %.2f pp |\n",
        a.mae_pp, a.mae_constant_pp);
    md += absl::StrFormat("| spread (sd) of the simulated / predicted rate | %.2f / %.2f pp |\n",
                          a.sd_simulated_pp, a.sd_predicted_pp);
    if (a.groups > 0) {
      md += absl::StrFormat(
          "| best of 16 runs picked by prediction / by simulation: gain over the group mean (%d "
          "groups) | "
          "%+.2f / %+.2f pp |\n",
          a.groups, a.selection_gain_pp, a.oracle_gain_pp);
    } else {
      md +=
          "| best of 16 runs picked by prediction / by simulation | fewer than 16 held-out runs "
          "|\n";
    }
  }
  md += "\n## Figures\n\n";
  if (figures) {
    md += "![ROC](roc.png)\n\n![per NT](per_nt.png)\n\n";
    if (e.rate && !e.rate->simulated.empty()) md += "![rate](rate.png)\n";
  } else {
    md +=
        "gnuplot was not available: the data files (`roc_svm.dat`, `roc_knn.dat`, `per_nt.dat`, "
        "`rate.dat`) are in this directory.\n";
  }
  return md;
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
      {"rate-fraction", true,
       "share of runs held out for the swarm-rate figure, and again for its calibration (default "
       "0.1)"},
      {"no-rate", false, "skip the swarm-rate figure (it trains every robot)"},
      {"seed", true, "seed of the fold shuffle, robot sample and rate split (default 1)"},
  };
  for (FlagSpec& s : FeatureFlagSpecs()) specs.push_back(s);
  for (FlagSpec& s : JobFlagSpecs()) specs.push_back(s);
  Flags flags;
  const std::string cmd = "evaluate";
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on, ParseOrHelp(cmd, kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.Has("data") || !flags.Has("report"))
    return absl::InvalidArgumentError("--data and --report are required");
  if (flags.Has("robots") && flags.Has("sample-per-type"))
    return absl::InvalidArgumentError("give --robots or --sample-per-type, not both");
  auto folds_n = flags.Int("folds", 10, 2, 1000);
  auto per_type = flags.Int("sample-per-type", 0, 1, 100000);
  auto knn_k = flags.Int("knn-k", 51, 1, 100000);
  auto rate_fraction = flags.Double("rate-fraction", 0.1, 0.01, 0.4);
  auto seed = flags.UInt64("seed", 1);
  auto threads = ThreadsFromFlags(flags);
  for (const absl::Status& s : {folds_n.status(), per_type.status(), knn_k.status(),
                                rate_fraction.status(), seed.status(), threads.status()}) {
    if (!s.ok()) return s;
  }
  const auto start = std::chrono::steady_clock::now();
  ASTROCONV_ASSIGN_OR_RETURN(auto input, LoadLearningInput(flags));
  const Dataset* data = input.data.get();
  const FocalPlane* plane = input.plane.get();
  const FeatureBuilder& features = *input.features;
  const HyperTable& hyper = input.hyper;
  const Scenario scenario = data->header().scenario;

  std::vector<int> robots;
  std::string robots_how;
  if (flags.Has("robots")) {
    const std::string list = flags.Get("robots");
    for (absl::string_view part : absl::StrSplit(absl::string_view(list), ',')) {
      int id = 0;
      if (!absl::SimpleAtoi(part, &id) || id < 0 || id >= data->robots()) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "--robots: '%s' is not a robot id in [0, %d]", std::string(part), data->robots() - 1));
      }
      robots.push_back(id);
    }
    std::sort(robots.begin(), robots.end());
    robots.erase(std::unique(robots.begin(), robots.end()), robots.end());
    robots_how = "robots " + flags.Get("robots");
  } else if (flags.Has("sample-per-type")) {
    robots = SampleRobotsPerType(*plane, static_cast<int>(*per_type), *seed);
    robots_how = absl::StrFormat("%d robots of each neighbourhood type (seed %d): %s", *per_type,
                                 *seed, absl::StrJoin(robots, ","));
  } else {
    for (int i = 0; i < data->robots(); ++i) robots.push_back(i);
    robots_how = "every robot";
  }
  const std::string dir = flags.Get("report");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return absl::PermissionDeniedError(dir + ": " + ec.message());

  SilenceLibsvm();
  EvaluationOptions options;
  options.folds = static_cast<int>(*folds_n);
  options.seed = *seed;
  options.robots = robots;
  options.knn_k = static_cast<int>(*knn_k);
  if (!flags.Has("knn-k") && !hyper.empty() && hyper.entries().begin()->second.knn_k > 0) {
    options.knn_k = hyper.entries().begin()->second.knn_k;  // tuned beside the SVM
  }
  options.swarm_rate = !flags.Has("no-rate");
  options.rate_fraction = *rate_fraction;
  ASTROCONV_ASSIGN_OR_RETURN(const Evaluation e,
                             Evaluate(*data, *plane, features, hyper, options,
                                      ProgressRunner(*threads, !flags.Has("quiet"))));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  const Report report{flags.Get("data"), dir,   scenario, features.options(), *plane, *data,
                      robots_how,        *seed, seconds};
  const std::string json = MetricsJson(report, e);
  std::ofstream(dir + "/metrics.json") << json << "\n";
  const bool figures = WriteFigures(report, e);
  std::string md = ReportMarkdown(report, e, hyper, figures);
  if (scenario == Scenario::kGeneralized)
    md += PcaSection(report, ParityScalingPca(*data, *plane, features, robots));
  std::ofstream(dir + "/report.md") << md;
  if (flags.Has("json")) {
    std::printf("%s\n", json.c_str());
  } else {
    std::printf("%s", md.c_str());
  }
  return absl::OkStatus();
}

}  // namespace astroconv::cli
