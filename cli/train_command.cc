// astroconv train: one RBF SVM per robot from a dataset, calibrated, into a model bundle.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <optional>
#include <thread>
#include <utility>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/parallel.h"
#include "core/base/json_writer.h"
#include "core/base/random.h"
#include "core/base/status_macros.h"
#include "core/base/utc_time.h"
#include "core/eval/fast_evaluator.h"
#include "core/learn/bundle_builder.h"
#include "core/learn/bundle_score.h"
#include "core/learn/cross_validation.h"
#include "core/learn/pooled_teacher.h"
#include "core/learn/svm_training.h"
#include "core/learn/trainer.h"
#include "core/model/model_bundle.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv train --data FILE --out BUNDLE|SHARD [--hyper FILE] [--features SET] "
    "[--first-runs N] [--shard K/N] [--teacher BUNDLE|POOL[,...] [--teacher-c C] "
    "[--teacher-epsilon E] | [--teacher-fit ridge [--fit-data FILE] [--fit-runs N] "
    "[--centres N] [--ridge-lambda L]]] "
    "[--wok-dir DIR] [--threads T] [--json]";

// The teachers' mean decision values in `runs`, run-major, and their checksums (one per entry).
// Each teacher is a bundle (every robot) or a pooled teacher (astroconv pool train: its interior
// robots); each robot takes the mean of the entries that cover it, and every robot must be
// covered by one. Every path is checked to be a file before any is evaluated (a large teacher
// takes minutes), and a path named several times is evaluated once and counted as often.
absl::Status TeacherDecisions(const std::string& list, const LearningInput& input,
                              const Dataset& data, std::string_view what,
                              const std::vector<int>& runs, int threads, bool progress,
                              std::vector<double>& values, std::vector<std::string>& checksums) {
  const std::vector<std::string> paths = absl::StrSplit(list, ',');
  for (const std::string& path : paths) {
    if (path.empty())
      return absl::InvalidArgumentError(absl::StrFormat("--teacher: an empty entry in '%s'", list));
    if (!std::filesystem::is_regular_file(path))
      return absl::NotFoundError(absl::StrFormat("--teacher: %s: no such file", path));
  }
  if (runs.empty())
    return absl::InvalidArgumentError(absl::StrFormat("--teacher: %s are none", what));
  const size_t nz = static_cast<size_t>(data.robots());
  std::vector<double> sum(runs.size() * nz, 0.0);
  std::vector<int> covered(nz, 0);
  std::vector<std::string> unique;
  for (const std::string& path : paths)
    if (std::find(unique.begin(), unique.end(), path) == unique.end()) unique.push_back(path);
  for (const std::string& path : unique) {
    const int times = static_cast<int>(std::count(paths.begin(), paths.end(), path));
    if (progress)
      std::fprintf(stderr, "train: the teacher %s's decisions in %zu runs\n", path.c_str(),
                   runs.size());
    std::vector<double> v;
    if (IsPooledTeacherFile(path)) {
      auto pool = LoadPooledTeacher(path);
      if (!pool.ok()) {
        return absl::Status(pool.status().code(),
                            absl::StrFormat("--teacher: %s", pool.status().message()));
      }
      const FeatureBuilder features =
          PooledFeatureBuilder(*pool, *input.plane, input.feature_options);
      auto dec = PooledDecisions(*pool, *input.plane, features, data, runs,
                                 ProgressRunner(threads, progress));
      if (!dec.ok()) {
        return absl::Status(dec.status().code(),
                            absl::StrFormat("--teacher %s: %s", path, dec.status().message()));
      }
      v = *std::move(dec);
      checksums.insert(checksums.end(), static_cast<size_t>(times), pool->checksum);
    } else {
      auto teacher = ModelBundle::Load(path);
      if (!teacher.ok()) {
        return absl::Status(teacher.status().code(),
                            absl::StrFormat("--teacher: %s", teacher.status().message()));
      }
      auto bundle = std::make_shared<const ModelBundle>(*std::move(teacher));
      if (absl::Status s = CheckSameLayout(*bundle, data, what); !s.ok())
        return absl::Status(s.code(), absl::StrFormat("--teacher %s: %s", path, s.message()));
      auto evaluator = FastEvaluator::Create(
          bundle, {.threads = threads, .isa = std::nullopt, .prefetch = std::nullopt});
      if (!evaluator.ok()) {
        return absl::Status(evaluator.status().code(),
                            absl::StrFormat("--teacher %s cannot be served: %s", path,
                                            evaluator.status().message()));
      }
      v = BundleDecisions(**evaluator, data, runs);
      checksums.insert(checksums.end(), static_cast<size_t>(times), bundle->checksum());
    }
    for (size_t i = 0; i < nz; ++i) {
      if (std::isnan(v[i])) continue;  // not this teacher's robot (the same in every run)
      covered[i] += times;
      for (size_t k = 0; k < runs.size(); ++k) sum[k * nz + i] += times * v[k * nz + i];
    }
  }
  for (size_t i = 0; i < nz; ++i) {
    if (covered[i] == 0) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "--teacher: robot %d is covered by no teacher (a pooled teacher covers the interior "
          "robots only: give a bundle beside it)",
          i));
    }
  }
  values.assign(sum.size(), 0.0);
  for (size_t k = 0; k < runs.size(); ++k)
    for (size_t i = 0; i < nz; ++i)
      values[k * nz + i] = sum[k * nz + i] / static_cast<double>(covered[i]);
  return absl::OkStatus();
}

}  // namespace

absl::Status TrainCommand(const std::vector<std::string>& args) {
  std::vector<FlagSpec> specs = {
      {"data", true, "dataset (astroconv simulate --out, or dataset import)"},
      {"out", true, "model bundle to write"},
      {"hyper", true, "hyperparameter CSV (astroconv tune); default: the paper's Table 1/2 case I"},
      {"calibration-fraction", true, "runs held out to calibrate the probabilities (default 0.1)"},
      {"seed", true, "seed of the calibration split (default 1)"},
      {"shard", true,
       "K/N: train only the K-th of N contiguous robot ranges and write a model shard to --out "
       "(astroconv bundle merge assembles the shards; deploy/slurm)"},
      {"first-runs", true,
       "N: train (and calibrate) on the dataset's first N runs only (a learning curve's "
       "points; scripts/learning-curve.sh)"},
      {"teacher", true,
       "TEACHER[,TEACHER...]: distil the teachers' decision values (bundles trained on more "
       "runs, or pooled teachers of the interior or all robots: astroconv pool train; several: "
       "each "
       "robot takes the mean of those covering it) into the models instead of fitting the "
       "outcomes: each SVM an "
       "epsilon-SVR of the teacher on the training runs, calibrated on the outcomes "
       "(docs/LEARNING.md, \"Distillation\")"},
      {"teacher-fit", true,
       "with --teacher: svr (default: an epsilon-SVR of the teacher on the training runs) or "
       "ridge (every training run a centre, the coefficients fitted by least squares to the "
       "teacher on the fit runs: docs/LEARNING.md, \"Ridge distillation\")"},
      {"fit-data", true,
       "with --teacher-fit ridge: the dataset whose runs the teacher labels for the fit (its "
       "outcomes are not read: `simulate --max-steps 1` makes one in seconds; default --data)"},
      {"fit-runs", true,
       "with --teacher-fit ridge: the fit data's first N complete runs (default all)"},
      {"centres", true,
       "with --teacher-fit ridge: the first N training runs are the centres, and the bundle stores "
       "only those (default all: its serving cost follows its stored runs)"},
      {"ridge-lambda", true,
       "with --teacher-fit ridge: the ridge, relative to the normal matrix's mean diagonal "
       "(default 1e-5)"},
      {"teacher-c", true, "with --teacher: the SVR's coefficient bound C (default 1)"},
      {"teacher-epsilon", true,
       "with --teacher: the SVR's tube half-width in decision units (default 0.1; wider: fewer "
       "support vectors)"},
      BundleWokDirFlagSpec(),
  };
  for (FlagSpec& s : FeatureFlagSpecs()) specs.push_back(s);
  for (FlagSpec& s : JobFlagSpecs()) specs.push_back(s);
  Flags flags;
  const std::string cmd = "train";
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on, ParseOrHelp(cmd, kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.Has("data") || !flags.Has("out"))
    return absl::InvalidArgumentError("--data and --out are required");
  ASTROCONV_ASSIGN_OR_RETURN(auto fraction, flags.Double("calibration-fraction", 0.1, 0.01, 0.5));
  ASTROCONV_ASSIGN_OR_RETURN(auto seed, flags.UInt64("seed", 1));
  ASTROCONV_ASSIGN_OR_RETURN(auto threads, ThreadsFromFlags(flags));
  const auto start = std::chrono::steady_clock::now();
  ASTROCONV_ASSIGN_OR_RETURN(auto input, LoadLearningInput(flags));
  ASTROCONV_ASSIGN_OR_RETURN(auto naming, NamingLayout(flags, input.data->header()));
  const Dataset* data = input.data.get();
  const FocalPlane* plane = input.plane.get();
  const FeatureBuilder& features = *input.features;
  const HyperTable& hyper = input.hyper;
  const Scenario scenario = data->header().scenario;
  if (data->runs() < 10)
    return absl::InvalidArgumentError("a dataset of at least 10 runs is needed");
  ASTROCONV_ASSIGN_OR_RETURN(auto first_runs,
                             flags.Int("first-runs", data->runs(), 10, data->runs()));
  std::vector<int> train_runs, calib_runs;
  SplitRuns(static_cast<int>(first_runs), fraction, seed, train_runs, calib_runs);
  SilenceLibsvm();
  const int robots = data->robots();
  int first = 0, last = robots;  // the robots trained here
  int shard_k = 0, shard_n = 0;
  if (flags.Has("shard")) {
    const std::string spec = flags.Get("shard");
    if (std::sscanf(spec.c_str(), "%d/%d", &shard_k, &shard_n) != 2 || shard_n < 1 || shard_k < 0 ||
        shard_k >= shard_n || spec != absl::StrFormat("%d/%d", shard_k, shard_n)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("--shard: '%s' is not K/N with 0 <= K < N", spec));
    }
    first = static_cast<int>(static_cast<long long>(robots) * shard_k / shard_n);
    last = static_cast<int>(static_cast<long long>(robots) * (shard_k + 1) / shard_n);
  }
  // Distillation: the teachers' mean decision values in the training runs, run-major.
  std::vector<double> teacher_values;
  std::vector<std::string> teacher_checksums;
  DistillParams distill;
  RidgeDistillParams ridge;
  const bool distilling = flags.Has("teacher");
  if (!distilling &&
      (flags.Has("teacher-c") || flags.Has("teacher-epsilon") || flags.Has("teacher-fit")))
    return absl::InvalidArgumentError(
        "--teacher-c, --teacher-epsilon and --teacher-fit need --teacher");
  const std::string fit = flags.Get("teacher-fit", "svr");
  if (fit != "svr" && fit != "ridge")
    return absl::InvalidArgumentError("--teacher-fit: '" + fit + "' is not svr or ridge");
  const bool by_ridge = fit == "ridge";
  if (!by_ridge && (flags.Has("fit-data") || flags.Has("fit-runs") || flags.Has("ridge-lambda") ||
                    flags.Has("centres")))
    return absl::InvalidArgumentError(
        "--fit-data, --fit-runs, --centres and --ridge-lambda need --teacher-fit ridge");
  if (by_ridge && (flags.Has("teacher-c") || flags.Has("teacher-epsilon")))
    return absl::InvalidArgumentError(
        "--teacher-c and --teacher-epsilon are the SVR's: not with --teacher-fit ridge");
  // Ridge: the runs the teacher labels for the fit (another dataset, or the training data).
  std::unique_ptr<Dataset> fit_data_owned;
  const Dataset* fit_data = data;
  std::vector<int> fit_runs;
  if (by_ridge) {
    if (flags.Has("fit-data")) {
      ASTROCONV_ASSIGN_OR_RETURN(auto fd, Dataset::Load(flags.Get("fit-data")));
      fit_data_owned = std::make_unique<Dataset>(std::move(fd));
      fit_data = fit_data_owned.get();
      if (absl::Status s = CheckSameLayout(data->header().bases, scenario, "the training runs",
                                           data->header().layout, *fit_data, "--fit-data");
          !s.ok())
        return s;
    }
    const int complete = static_cast<int>(fit_data->CompleteRuns().size());
    if (complete < 1) return absl::InvalidArgumentError("--fit-data has no complete run");
    ASTROCONV_ASSIGN_OR_RETURN(auto n, flags.Int("fit-runs", complete, 1, complete));
    fit_runs = fit_data->CompleteRuns(static_cast<int>(n));
    ASTROCONV_ASSIGN_OR_RETURN(ridge.lambda, flags.Double("ridge-lambda", 1e-5, 0.0, 1e3));
    const int all = static_cast<int>(train_runs.size());
    ASTROCONV_ASSIGN_OR_RETURN(auto centres, flags.Int("centres", all, 1, all));
    train_runs.resize(static_cast<size_t>(centres));
  }
  if (distilling) {
    ASTROCONV_ASSIGN_OR_RETURN(distill.c, flags.Double("teacher-c", 1.0, 1e-6, 1e6));
    ASTROCONV_ASSIGN_OR_RETURN(distill.epsilon, flags.Double("teacher-epsilon", 0.1, 0.0, 100.0));
    ASTROCONV_RETURN_IF_ERROR(TeacherDecisions(
        flags.Get("teacher"), input, by_ridge ? *fit_data : *data,
        by_ridge ? "the fit runs" : "the training runs", by_ridge ? fit_runs : train_runs, threads,
        !flags.Has("quiet"), teacher_values, teacher_checksums));
  }

  const int count = last - first;
  std::vector<absl::StatusOr<RobotModel>> models(static_cast<size_t>(count),
                                                 absl::UnknownError(""));
  Progress progress("train", count, 0, !flags.Has("quiet"));
  ASTROCONV_RETURN_IF_ERROR(ParallelFor(
      count, threads,
      [&](int k) {
        const int i = first + k;
        const Hyper h = hyper.For(plane->NeighbourhoodType(i));
        if (!distilling) {
          models[static_cast<size_t>(k)] =
              TrainRobot(*data, features, i, h, train_runs, calib_runs);
        } else if (by_ridge) {
          models[static_cast<size_t>(k)] =
              RidgeDistillRobot(*data, features, i, h, train_runs, *fit_data, fit_runs,
                                RobotColumn(teacher_values, robots, i), ridge, calib_runs);
        } else {
          models[static_cast<size_t>(k)] =
              DistillRobot(*data, features, i, h, train_runs,
                           RobotColumn(teacher_values, robots, i), distill, calib_runs);
        }
        return models[static_cast<size_t>(k)].status();
      },
      &progress));
  std::vector<RobotModel> trained;
  for (auto& m : models)
    trained.push_back(*std::move(m));  // all OK: ParallelFor returned the first failure
  BundleInfo info;
  info.layout = data->header().layout;
  info.scenario = scenario;
  info.hyper = hyper;
  info.features = input.feature_options;
  info.training_data = std::filesystem::absolute(flags.Get("data")).string();
  info.training_checksum = data->OutcomeChecksum();
  info.training_runs = static_cast<int>(train_runs.size());
  info.calibration_runs = static_cast<int>(calib_runs.size());
  info.command = CommandLine();
  info.created_utc = UtcTimestamp();
  if (distilling) {
    info.teachers = std::move(teacher_checksums);
    if (by_ridge) {
      info.teacher_fit = "ridge";
      info.teacher_fit_runs = static_cast<std::int32_t>(fit_runs.size());
      info.teacher_fit_checksum = fit_data->OutcomeChecksum();
      info.teacher_lambda = ridge.lambda;
    } else {
      info.teacher_fit = "svr";
      info.teacher_c = distill.c;
      info.teacher_epsilon = distill.epsilon;
    }
  }
  // The teachers in the output, a shard's and a bundle's alike.
  auto put_teachers = [&](JsonWriter& w) {
    if (!distilling) return;
    w.Key("teacher_checksums").BeginArray();
    for (const std::string& c : info.teachers) w.String(c);
    w.EndArray();
  };
  auto print_teachers = [&] {
    if (distilling) {
      std::printf("distilled from %s (%s)\n", flags.Get("teacher").c_str(),
                  absl::StrJoin(info.teachers, ", ").c_str());
    }
  };
  if (flags.Has("shard")) {
    ModelShard shard;
    shard.info = info;
    shard.robots = robots;
    shard.first_robot = first;
    shard.dataset_runs = data->runs();
    shard.models = std::move(trained);
    long svs = 0;
    for (const RobotModel& m : shard.models) svs += static_cast<long>(m.svm.sv_rows.size());
    ASTROCONV_RETURN_IF_ERROR(SaveModelShard(shard, flags.Get("out")));
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (flags.Has("json")) {
      JsonWriter w;
      w.BeginObject()
          .Key("robots")
          .Int(count)
          .Key("first_robot")
          .Int(first)
          .Key("shard")
          .String(flags.Get("shard"))
          .Key("seconds")
          .Double(secs)
          .Key("support_vectors")
          .Int(svs)
          .Key("models")
          .String(flags.Get("out"));
      put_teachers(w);
      w.EndObject();
      std::printf("%s\n", w.str().c_str());
    } else {
      std::printf(
          "trained robots %d..%d (shard %s) in %.1f s: %ld support vectors, model shard %s\n",
          first, last - 1, flags.Get("shard").c_str(), secs, svs, flags.Get("out").c_str());
      print_teachers();
    }
    return absl::OkStatus();
  }
  ASTROCONV_ASSIGN_OR_RETURN(auto bundle,
                             BuildBundle(info, *data, std::move(trained), naming.get()));
  // Verifies what was written, with the server's checks.
  ASTROCONV_ASSIGN_OR_RETURN(auto reloaded, SaveServableBundle(bundle, flags.Get("out")));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (flags.Has("json")) {
    JsonWriter w;
    w.BeginObject()
        .Key("robots")
        .Int(robots)
        .Key("seconds")
        .Double(seconds)
        .Key("support_vectors")
        .Int(reloaded->support_vectors())
        .Key("bundle")
        .String(flags.Get("out"))
        .Key("bundle_checksum")
        .String(reloaded->checksum())
        .Key("bundle_bytes")
        .Int(static_cast<int64_t>(std::filesystem::file_size(flags.Get("out"))))
        .Key("scenario")
        .String(ScenarioName(scenario))
        .Key("features")
        .String(FeatureSetName(info.features.set))
        .Key("training_runs")
        .Int(info.training_runs)
        .Key("calibration_runs")
        .Int(info.calibration_runs)
        .Key("stored_runs")
        .Int(reloaded->stored_runs());
    put_teachers(w);
    w.EndObject();
    std::printf("%s\n", w.str().c_str());
  } else {
    std::printf(
        "trained %d robots on %d runs (%d held out for calibration) in %.1f s: %ld support "
        "vectors, bundle %s (%s)\n",
        robots, info.training_runs, info.calibration_runs, seconds, reloaded->support_vectors(),
        flags.Get("out").c_str(), reloaded->checksum().c_str());
    print_teachers();
  }
  return absl::OkStatus();
}

}  // namespace astroconv::cli
