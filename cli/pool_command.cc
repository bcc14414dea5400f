// astroconv pool train|decisions: a distillation teacher trained on the pooled rows of the
// interior robots (core/learn/pooled_teacher.h), and its decision values on a dataset.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "absl/strings/str_format.h"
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
    "[--rows N] [--first-runs N] [--sigma S] [--c C] [--omega1 W] [--seed S] [--threads N] "
    "[--json] [--quiet]\n"
    "       astroconv pool decisions POOL --data DATASET --out FILE.csv [--threads N] [--quiet]";

absl::Status Train(const std::vector<std::string>& args) {
  std::vector<FlagSpec> specs = {
      {"data", true, "dataset (astroconv simulate --out)"},
      {"out", true, "pooled teacher to write"},
      {"rows", true, "pooled rows drawn from the runs x interior robots (default 50000)"},
      {"first-runs", true, "N: draw from the dataset's first N runs only (default: all)"},
      {"sigma", true, "RBF width (default 1.6, the six-neighbour approach models')"},
      {"c", true, "SVM C (default 1)"},
      {"omega1", true, "weight of class 1, converged (default 0.8)"},
      {"seed", true, "seed of the rows drawn (default 1)"},
  };
  for (FlagSpec& s : FeatureFlagSpecs()) specs.push_back(s);
  for (FlagSpec& s : JobFlagSpecs()) specs.push_back(s);
  Flags flags;
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on,
                             ParseOrHelp("pool train", kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.Has("data") || !flags.Has("out"))
    return absl::InvalidArgumentError("--data and --out are required");
  PooledTrainParams p;
  ASTROCONV_ASSIGN_OR_RETURN(auto rows, flags.Int("rows", 50000, 2, 10'000'000));
  p.rows = static_cast<int>(rows);
  ASTROCONV_ASSIGN_OR_RETURN(p.svm.sigma, flags.Double("sigma", 1.6, 1e-3, 1e3));
  ASTROCONV_ASSIGN_OR_RETURN(p.svm.c, flags.Double("c", 1.0, 1e-6, 1e6));
  ASTROCONV_ASSIGN_OR_RETURN(p.svm.omega1, flags.Double("omega1", 0.8, 1e-3, 1e3));
  ASTROCONV_ASSIGN_OR_RETURN(p.seed, flags.UInt64("seed", 1));
  p.svm.cache_mb = 2000;
  ASTROCONV_ASSIGN_OR_RETURN(auto threads, ThreadsFromFlags(flags));
  if (!flags.Has("features"))
    return absl::InvalidArgumentError(
        "--features approach (or ring) is required: the pooled "
        "rows carry the approach features");
  const auto start = std::chrono::steady_clock::now();
  ASTROCONV_ASSIGN_OR_RETURN(auto input, LoadLearningInput(flags));
  const Dataset& data = *input.data;
  ASTROCONV_ASSIGN_OR_RETURN(auto first_runs, flags.Int("first-runs", data.runs(), 1, data.runs()));
  std::vector<int> runs;
  for (int r = 0; r < first_runs; ++r)
    if (data.done(r)) runs.push_back(r);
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
        .Key("support_vectors")
        .Int(static_cast<int64_t>(t.coef.size()))
        .Key("seconds")
        .Double(seconds)
        .EndObject();
    std::printf("%s\n", w.str().c_str());
  } else {
    std::printf(
        "wrote %s (checksum %s): one SVM of %zu interior robots, %d rows of %d runs, %d features, "
        "%zu support vectors, %.1f s\n",
        out.c_str(), t.checksum.c_str(), t.robots.size(), t.rows, t.training_runs, t.dimension,
        t.coef.size(), seconds);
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
  ASTROCONV_ASSIGN_OR_RETURN(auto input, LoadLearningInput(flags));
  const Dataset& data = *input.data;
  const FeatureBuilder features = PooledFeatureBuilder(t, *input.plane, input.feature_options);
  std::vector<int> runs;
  for (int r = 0; r < data.runs(); ++r)
    if (data.done(r)) runs.push_back(r);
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

}  // namespace

absl::Status PoolCommand(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::printf("usage: %s\n", kUsage);
    return args.empty() ? absl::InvalidArgumentError("") : absl::OkStatus();  // usage printed
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "train") return Train(rest);
  if (args[0] == "decisions") return Decisions(rest);
  return absl::InvalidArgumentError(
      absl::StrFormat("unknown action '%s'\nusage: %s", args[0], kUsage));
}

}  // namespace astroconv::cli
