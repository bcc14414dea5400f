// astroconv pool train|decisions|export: a distillation teacher trained on the pooled rows of the
// interior robots (core/learn/pooled_teacher.h), and its decision values on a dataset.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/parallel.h"
#include "core/base/json_writer.h"
#include "core/base/status_macros.h"
#include "core/learn/pooled_teacher.h"
#include "core/learn/svm_training.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv pool train --data DATASET --out POOL --features approach|ring [--clearance-clip MM] "
    "[--model svm|mlp] [--robots interior|all] [--rows N] [--first-runs N] [--sigma S] [--c C] "
    "[--omega1 W] "
    "[--layers W,W,...] [--epochs N] [--batch N] [--learning-rate R] [--validation-runs N] "
    "[--seed S] [--threads N] [--json] [--quiet]\n"
    "       astroconv pool decisions POOL --data DATASET --out FILE.csv [--threads N] [--quiet]\n"
    "       astroconv pool export --data DATASET --out ROWS.npy --features approach|ring "
    "[--clearance-clip MM] [--robots interior|all] [--first-runs N] [--quiet]";

absl::Status Train(const std::vector<std::string>& args) {
  std::vector<FlagSpec> specs = {
      {"data", true, "dataset (astroconv simulate --out)"},
      {"out", true, "pooled teacher to write"},
      {"model", true, "svm (libsvm's RBF C-SVC, default) or mlp (a multilayer perceptron)"},
      {"robots", true,
       "interior (six neighbours, each with six; default) or all (every robot, its missing "
       "neighbours marked: the pool teaches every robot)"},
      {"rows", true,
       "pooled rows drawn from the runs x pooled robots (default: 50000 for svm, all for mlp)"},
      {"first-runs", true, "N: draw from the dataset's first N runs only (default: all)"},
      {"sigma", true, "RBF width (default 1.6, the six-neighbour approach models')"},
      {"c", true, "SVM C (default 1)"},
      {"omega1", true, "weight of class 1, converged (default 0.8)"},
      {"layers", true, "mlp: hidden layer widths (default 128,128,64)"},
      {"epochs", true, "mlp: passes over the rows (default 8)"},
      {"batch", true, "mlp: rows a step (default 1024)"},
      {"learning-rate", true, "mlp: Adam's initial learning rate, decayed to 0 (default 0.002)"},
      {"validation-runs", true,
       "mlp: the last N runs pick the epoch and are not fitted (default: one in 30)"},
      {"seed", true, "seed of the rows drawn and the mlp's initial weights (default 1)"},
  };
  for (FlagSpec& s : FeatureFlagSpecs())
    if (s.name != "stack") specs.push_back(s);  // the pooled rows take approach features
  for (FlagSpec& s : JobFlagSpecs()) specs.push_back(s);
  Flags flags;
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on,
                             ParseOrHelp("pool train", kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.Has("data") || !flags.Has("out"))
    return absl::InvalidArgumentError("--data and --out are required");
  PooledTrainParams p;
  ASTROCONV_ASSIGN_OR_RETURN(p.model, ParsePooledModel(flags.Get("model", "svm")));
  const bool mlp = p.model == PooledModel::kMlp;
  ASTROCONV_ASSIGN_OR_RETURN(p.scope, ParsePoolScope(flags.Get("robots", "interior")));
  if (!mlp) {
    for (const char* f : {"layers", "epochs", "batch", "learning-rate", "validation-runs"})
      if (flags.Has(f))
        return absl::InvalidArgumentError(absl::StrFormat("--%s is for --model mlp", f));
  } else {
    for (const char* f : {"sigma", "c", "omega1"})
      if (flags.Has(f))
        return absl::InvalidArgumentError(absl::StrFormat("--%s is for --model svm", f));
  }
  ASTROCONV_ASSIGN_OR_RETURN(
      auto rows, flags.Int("rows", mlp ? 0 : 50000, mlp ? 0 : 2, mlp ? 2'000'000'000 : 10'000'000));
  p.rows = static_cast<int>(rows);
  if (mlp) {
    if (flags.Has("layers")) {
      auto widths = ParseMlpWidths(flags.Get("layers"));
      if (!widths.ok())
        return absl::InvalidArgumentError(absl::StrCat("--layers: ", widths.status().message()));
      p.mlp.hidden = *std::move(widths);
    }
    ASTROCONV_ASSIGN_OR_RETURN(auto epochs, flags.Int("epochs", 8, 1, 1000));
    ASTROCONV_ASSIGN_OR_RETURN(auto batch, flags.Int("batch", 1024, 1, 1'000'000));
    ASTROCONV_ASSIGN_OR_RETURN(p.mlp.learning_rate, flags.Double("learning-rate", 2e-3, 1e-7, 1.0));
    ASTROCONV_ASSIGN_OR_RETURN(auto vruns, flags.Int("validation-runs", 0, 1, 100'000'000));
    p.mlp.epochs = static_cast<int>(epochs);
    p.mlp.batch = static_cast<int>(batch);
    p.validation_runs = static_cast<int>(vruns);
    if (!flags.Has("quiet")) {
      p.on_epoch = [](int epoch, const MlpEpoch& e) {
        std::fprintf(stderr, "pooled MLP: epoch %d, %.0f s, validation log-loss %.4f, AUC %.4f\n",
                     epoch, e.seconds, e.validation_logloss, e.validation_auc);
      };
    }
  }
  ASTROCONV_ASSIGN_OR_RETURN(p.svm.sigma, flags.Double("sigma", 1.6, 1e-3, 1e3));
  ASTROCONV_ASSIGN_OR_RETURN(p.svm.c, flags.Double("c", 1.0, 1e-6, 1e6));
  ASTROCONV_ASSIGN_OR_RETURN(p.svm.omega1, flags.Double("omega1", 0.8, 1e-3, 1e3));
  ASTROCONV_ASSIGN_OR_RETURN(p.seed, flags.UInt64("seed", 1));
  p.svm.cache_mb = 2000;
  ASTROCONV_ASSIGN_OR_RETURN(auto threads, ThreadsFromFlags(flags));
  if (mlp) p.step_runner = ProgressRunner(threads, false);
  if (!flags.Has("features"))
    return absl::InvalidArgumentError(
        "--features approach (or ring) is required: the pooled "
        "rows carry the approach features");
  const auto start = std::chrono::steady_clock::now();
  ASTROCONV_ASSIGN_OR_RETURN(auto input, LoadLearningInput(flags, /*offers_stack=*/false));
  const Dataset& data = *input.data;
  ASTROCONV_ASSIGN_OR_RETURN(auto first_runs, flags.Int("first-runs", data.runs(), 1, data.runs()));
  const std::vector<int> runs = data.CompleteRuns(static_cast<int>(first_runs));
  SilenceLibsvm();
  ASTROCONV_ASSIGN_OR_RETURN(PooledTeacher t,
                             TrainPooledTeacher(data, *input.plane, *input.features, runs, p,
                                                ProgressRunner(threads, !flags.Has("quiet"))));
  const std::string out = flags.Get("out");
  ASTROCONV_RETURN_IF_ERROR(SavePooledTeacher(t, out));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (flags.Has("json")) {
    JsonWriter w;
    w.BeginObject()
        .Key("pool")
        .String(out)
        .Key("checksum")
        .String(t.checksum)
        .Key("pooled_robots")
        .Int(static_cast<int64_t>(t.robots.size()))
        .Key("training_runs")
        .Int(t.training_runs)
        .Key("rows")
        .Int(t.rows)
        .Key("dimension")
        .Int(t.dimension)
        .Key("model")
        .String(std::string(PooledModelName(t.model)))
        .Key("robots")
        .String(std::string(PoolScopeName(t.scope)));
    if (mlp) {
      w.Key("parameters")
          .Int(static_cast<int64_t>(t.mlp.params.size()))
          .Key("best_epoch")
          .Int(t.best_epoch)
          .Key("validation_runs")
          .Int(t.validation_runs)
          .Key("validation_logloss")
          .Double(t.validation_logloss)
          .Key("validation_auc")
          .Double(t.validation_auc);
    } else {
      w.Key("support_vectors").Int(static_cast<int64_t>(t.coef.size()));
    }
    w.Key("seconds").Double(seconds).EndObject();
    std::printf("%s\n", w.str().c_str());
  } else if (mlp) {
    std::printf(
        "wrote %s (checksum %s): one MLP of %zu %s robots, %d rows of %d runs, %d features, "
        "layers %s, %zu parameters, epoch %d of %d kept (validation log-loss %.4f, AUC %.4f on %d "
        "runs), %.1f s\n",
        out.c_str(), t.checksum.c_str(), t.robots.size(), PoolScopeName(t.scope).data(), t.rows,
        t.training_runs - t.validation_runs, t.dimension, absl::StrJoin(t.mlp.sizes, ",").c_str(),
        t.mlp.params.size(), t.best_epoch, t.epochs, t.validation_logloss, t.validation_auc,
        t.validation_runs, seconds);
  } else {
    std::printf(
        "wrote %s (checksum %s): one SVM of %zu %s robots, %d rows of %d runs, %d features, "
        "%zu support vectors, %.1f s\n",
        out.c_str(), t.checksum.c_str(), t.robots.size(), PoolScopeName(t.scope).data(), t.rows,
        t.training_runs, t.dimension, t.coef.size(), seconds);
  }
  return absl::OkStatus();
}

absl::Status Decisions(const std::vector<std::string>& args) {
  std::vector<FlagSpec> specs = {
      {"data", true, "dataset whose complete runs to decide"},
      {"out", true, "CSV: run,robot,decision,converged for the teacher's robots"},
  };
  for (FlagSpec& s : JobFlagSpecs()) specs.push_back(s);
  Flags flags;
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on,
                             ParseOrHelp("pool decisions", kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (flags.positional().size() != 1) return absl::InvalidArgumentError("give exactly one POOL");
  if (!flags.Has("data") || !flags.Has("out"))
    return absl::InvalidArgumentError("--data and --out are required");
  ASTROCONV_ASSIGN_OR_RETURN(auto threads, ThreadsFromFlags(flags));
  ASTROCONV_ASSIGN_OR_RETURN(PooledTeacher t, LoadPooledTeacher(flags.positional()[0]));
  ASTROCONV_ASSIGN_OR_RETURN(auto input, LoadLearningInput(flags, /*offers_stack=*/false));
  const Dataset& data = *input.data;
  const FeatureBuilder features = PooledFeatureBuilder(t, *input.plane, input.feature_options);
  const std::vector<int> runs = data.CompleteRuns();
  ASTROCONV_ASSIGN_OR_RETURN(auto dec,
                             PooledDecisions(t, *input.plane, features, data, runs,
                                             ProgressRunner(threads, !flags.Has("quiet"))));
  const std::string out = flags.Get("out");
  const size_t nz = static_cast<size_t>(data.robots());
  ASTROCONV_RETURN_IF_ERROR(WriteFileAtomically(out, [&](std::FILE* f) {
    std::fprintf(f, "run,robot,decision,converged\n");
    for (size_t k = 0; k < runs.size(); ++k) {
      for (int robot : t.robots) {
        std::fprintf(f, "%zu,%d,%.17g,%d\n", k, robot, dec[k * nz + static_cast<size_t>(robot)],
                     data.converged(runs[k], robot) ? 1 : 0);
      }
    }
  }));
  if (!flags.Has("quiet"))
    std::printf("wrote %s: %zu runs x %zu robots\n", out.c_str(), runs.size(), t.robots.size());
  return absl::OkStatus();
}

// Every pooled row of the complete runs, for teachers fitted outside (a NumPy .npy file of
// float32, C order, rows runs x pooled robots, columns: run index in the dataset, robot id,
// converged (0/1), then the row of PooledNeighbourhoods).
absl::Status Export(const std::vector<std::string>& args) {
  std::vector<FlagSpec> specs = {
      {"data", true, "dataset whose complete runs to export"},
      {"out", true, "NumPy .npy file (float32): run, robot, converged, the pooled row"},
      {"first-runs", true, "N: the dataset's first N runs only (default: all)"},
      {"robots", true, "interior (default) or all (pool train --robots)"},
  };
  for (FlagSpec& s : FeatureFlagSpecs())
    if (s.name != "stack") specs.push_back(s);  // the pooled rows take approach features
  specs.push_back({"quiet", false, "no progress output"});
  Flags flags;
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on,
                             ParseOrHelp("pool export", kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.Has("data") || !flags.Has("out"))
    return absl::InvalidArgumentError("--data and --out are required");
  if (!flags.Has("features"))
    return absl::InvalidArgumentError("--features approach (or ring) is required");
  ASTROCONV_ASSIGN_OR_RETURN(auto input, LoadLearningInput(flags, /*offers_stack=*/false));
  const Dataset& data = *input.data;
  if (!HasApproachFeatures(input.features->options().set))
    return absl::InvalidArgumentError("pooled rows need --features approach or ring");
  ASTROCONV_ASSIGN_OR_RETURN(auto first_runs, flags.Int("first-runs", data.runs(), 1, data.runs()));
  ASTROCONV_ASSIGN_OR_RETURN(const PoolScope scope,
                             ParsePoolScope(flags.Get("robots", "interior")));
  const PooledNeighbourhoods pool(*input.plane, *input.features, scope);
  if (pool.robots().empty()) return absl::InvalidArgumentError("the layout has no robot to pool");
  const std::vector<int> runs = data.CompleteRuns(static_cast<int>(first_runs));
  const size_t m = pool.robots().size();
  const size_t d = static_cast<size_t>(pool.dimension());
  const size_t cols = 3 + d;
  const std::string out = flags.Get("out");
  ASTROCONV_RETURN_IF_ERROR(WriteFileAtomically(out, [&](std::FILE* f) {
    // .npy version 1.0: magic, header length, a Python dict literal padded to 64 bytes.
    std::string header = absl::StrFormat(
        "{'descr': '<f4', 'fortran_order': False, 'shape': (%zu, %zu), }", runs.size() * m, cols);
    while ((10 + header.size() + 1) % 64 != 0) header += ' ';
    header += '\n';
    const unsigned char magic[8] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
    std::fwrite(magic, 1, 6, f);
    std::fputc(1, f);
    std::fputc(0, f);
    const auto len = static_cast<std::uint16_t>(header.size());
    std::fputc(len & 0xff, f);
    std::fputc(len >> 8, f);
    std::fwrite(header.data(), 1, header.size(), f);
    std::vector<double> rows(m * d);
    std::vector<float> line(cols);
    for (int run : runs) {
      DatasetRunRows(pool, data, run, rows.data());
      for (size_t k = 0; k < m; ++k) {
        const int robot = pool.robots()[k];
        line[0] = static_cast<float>(run);
        line[1] = static_cast<float>(robot);
        line[2] = data.converged(run, robot) ? 1.0f : 0.0f;
        for (size_t c = 0; c < d; ++c) line[3 + c] = static_cast<float>(rows[k * d + c]);
        std::fwrite(line.data(), sizeof(float), cols, f);
      }
    }
  }));
  if (!flags.Has("quiet"))
    std::printf(
        "wrote %s: %zu runs x %zu %s robots, %zu columns (run, robot, converged, %zu features)\n",
        out.c_str(), runs.size(), m, PoolScopeName(scope).data(), cols, d);
  return absl::OkStatus();
}

}  // namespace

absl::Status PoolCommand(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::printf("usage: %s\n", kUsage);
    return args.empty() ? absl::InvalidArgumentError("") : absl::OkStatus();  // usage printed
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "train") return Train(rest);
  if (args[0] == "decisions") return Decisions(rest);
  if (args[0] == "export") return Export(rest);
  return absl::InvalidArgumentError(
      absl::StrFormat("unknown action '%s'\nusage: %s", args[0], kUsage));
}

}  // namespace astroconv::cli
