// astroconv bundle inspect|merge|export-libsvm|score: look into, assemble and score a model
// bundle.
#include <cstdio>
#include <filesystem>
#include <map>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "core/base/json_writer.h"
#include "core/base/status_macros.h"
#include "core/base/utc_time.h"
#include "core/eval/fast_evaluator.h"
#include "core/learn/bundle_builder.h"
#include "core/learn/bundle_score.h"
#include "core/model/libsvm_export.h"
#include "core/model/model_bundle.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv bundle inspect BUNDLE [--json]\n"
    "       astroconv bundle merge --data DATASET --out BUNDLE [--wok-dir DIR] [--json] SHARD...\n"
    "       astroconv bundle export-libsvm BUNDLE --robot ID --out FILE\n"
    "       astroconv bundle score BUNDLE --data HELDOUT [--group N] [--decisions FILE.csv] "
    "[--json]";

absl::Status Inspect(const std::vector<std::string>& args) {
  Flags flags;
  const std::string cmd = "bundle inspect";
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on,
                             ParseOrHelp(cmd, "astroconv bundle inspect BUNDLE [--json]", args,
                                         {{"json", false, "print JSON"}}, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (flags.positional().size() != 1) return absl::InvalidArgumentError("give exactly one BUNDLE");
  const std::string path = flags.positional()[0];
  auto servable = LoadServableBundle(path);  // the server's checks too
  if (!servable.ok()) return servable.status();
  const ModelBundle* b = servable->get();
  const BundleInfo& i = b->info();
  std::map<int, int> nt;
  for (int r = 0; r < b->robots(); ++r) ++nt[b->model(r).neighbourhood_type];
  if (flags.Has("json")) {
    JsonWriter w;
    w.BeginObject()
        .Key("bundle")
        .String(path)
        .Key("format_version")
        .Int(b->format_version())
        .Key("checksum")
        .String(b->checksum())
        .Key("bytes")
        .Int(static_cast<int64_t>(std::filesystem::file_size(path)))
        .Key("layout")
        .String(i.layout)
        .Key("scenario")
        .String(ScenarioName(i.scenario))
        .Key("robots")
        .Int(b->robots())
        .Key("support_vectors")
        .Int(b->support_vectors())
        .Key("stored_runs")
        .Int(b->stored_runs())
        .Key("parity_encoding")
        .BeginArray()
        .Double(i.encoding.clockwise)
        .Double(i.encoding.counter_clockwise)
        .EndArray()
        .Key("features")
        .String(FeatureSetName(i.features.set))
        .Key("clearance_clip_mm")
        .Double(i.features.clearance_clip_mm);
    if (IsStacked(i.features.set) && i.features.stack) {
      w.Key("stack_pool_checksum").String(i.features.stack->pool_checksum).Key("stack_layers");
      w.BeginArray();
      for (int n : i.features.stack->mlp.sizes) w.Int(n);
      w.EndArray();
    }
    w.Key("hyperparameters").BeginObject();
    for (const auto& [t, h] : i.hyper.entries()) {
      w.Key(absl::StrFormat("%d", t))
          .BeginObject()
          .Key("omega1")
          .Double(h.omega1)
          .Key("sigma")
          .Double(h.sigma)
          .EndObject();
    }
    w.EndObject().Key("neighbourhood_types").BeginObject();
    for (auto [t, c] : nt) w.Key(absl::StrFormat("%d", t)).Int(c);
    w.EndObject()
        .Key("calibration")
        .String(i.calibration)
        .Key("training_data")
        .String(i.training_data)
        .Key("training_checksum")
        .String(i.training_checksum)
        .Key("training_runs")
        .Int(i.training_runs)
        .Key("calibration_runs")
        .Int(i.calibration_runs)
        .Key("command")
        .String(i.command)
        .Key("created_utc")
        .String(i.created_utc)
        .Key("teachers")
        .BeginArray();
    for (const std::string& t : i.teachers) w.String(t);
    w.EndArray()
        .Key("teacher_c")
        .Double(i.teacher_c)
        .Key("teacher_epsilon")
        .Double(i.teacher_epsilon)
        .Key("teacher_fit")
        .String(i.teacher_fit)
        .Key("teacher_fit_runs")
        .Int(i.teacher_fit_runs)
        .Key("teacher_fit_checksum")
        .String(i.teacher_fit_checksum)
        .Key("teacher_lambda")
        .Double(i.teacher_lambda)
        .Key("named_robots")
        .Int(static_cast<int64_t>(b->names().positioner_ids.size()))
        .Key("fiducials")
        .Int(static_cast<int64_t>(b->names().fiducials.size()))
        .EndObject();
    std::printf("%s\n", w.str().c_str());
    return absl::OkStatus();
  }
  std::printf("%s: astroconv model bundle v%u, checksum %s\n", path.c_str(), b->format_version(),
              b->checksum().c_str());
  std::printf("layout %s, %s scenario, %d robots, %ld support vectors over %d stored runs\n",
              i.layout.c_str(), std::string(ScenarioName(i.scenario)).c_str(), b->robots(),
              b->support_vectors(), b->stored_runs());
  std::printf("features: %s", std::string(FeatureSetName(i.features.set)).c_str());
  if (i.features.set == FeatureSet::kClearance)
    std::printf(" (clearances clipped to %.3g mm)", i.features.clearance_clip_mm);
  if (HasApproachFeatures(i.features.set))
    std::printf(" (closest approaches along the free paths%s, clipped to [%.3g, %.3g] mm)",
                HasRingFeatures(i.features.set) ? " and the second ring's" : "", kApproachFloorMm,
                i.features.clearance_clip_mm);
  if (IsStacked(i.features.set) && i.features.stack) {
    const std::string layers = absl::StrJoin(i.features.stack->mlp.sizes, "-");
    std::printf(
        " (the logit of a pooled MLP of every robot, layers %s, %zu parameters, from pool %s; its "
        "rows' approach features clipped to [%.3g, %.3g] mm)",
        layers.c_str(), i.features.stack->mlp.params.size(),
        i.features.stack->pool_checksum.c_str(), kApproachFloorMm, i.features.clearance_clip_mm);
  }
  std::printf("\n");
  for (const auto& [t, h] : i.hyper.entries())
    std::printf("  NT%d: omega1 %.4g, sigma %.4g (%d robots)\n", t, h.omega1, h.sigma,
                nt.count(t) ? nt.at(t) : 0);
  std::printf("trained on %s (outcome checksum %s): %d runs, %d held out for calibration (%s)\n",
              i.training_data.c_str(), i.training_checksum.c_str(), i.training_runs,
              i.calibration_runs, i.calibration.c_str());
  std::printf("made %s by: %s\n", i.created_utc.c_str(), i.command.c_str());
  if (!i.teachers.empty() && i.teacher_fit == "ridge") {
    std::printf(
        "distilled from %zu teacher(s) %s: ridge fits on %d teacher-labelled runs (outcome "
        "checksum %s), lambda %.4g\n",
        i.teachers.size(), absl::StrJoin(i.teachers, ", ").c_str(), i.teacher_fit_runs,
        i.teacher_fit_checksum.c_str(), i.teacher_lambda);
  } else if (!i.teachers.empty()) {
    std::printf("distilled from %zu teacher(s) %s: epsilon-SVRs, C %.4g, tube %.4g\n",
                i.teachers.size(), absl::StrJoin(i.teachers, ", ").c_str(), i.teacher_c,
                i.teacher_epsilon);
  }
  const LayoutNames& names = b->names();
  if (names.named()) {
    std::printf("robots named by SDSS-V positioner and hole ids (robot 0: positioner %d, hole %s)",
                names.positioner_ids[0], names.hole_ids[0].c_str());
  } else {
    std::printf("robots named by layout id only");
  }
  std::printf("; %zu fiducials\n", names.fiducials.size());
  return absl::OkStatus();
}

absl::Status ExportLibsvm(const std::vector<std::string>& args) {
  Flags flags;
  const std::string cmd = "bundle export-libsvm";
  ASTROCONV_ASSIGN_OR_RETURN(
      const bool go_on,
      ParseOrHelp(cmd, "astroconv bundle export-libsvm BUNDLE --robot ID --out FILE", args,
                  {{"robot", true, "robot id"}, {"out", true, "libsvm model file to write"}},
                  flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (flags.positional().size() != 1 || !flags.Has("robot") || !flags.Has("out")) {
    return absl::InvalidArgumentError("give BUNDLE, --robot ID and --out FILE");
  }
  ASTROCONV_ASSIGN_OR_RETURN(auto b, ModelBundle::Load(flags.positional()[0]));
  ASTROCONV_ASSIGN_OR_RETURN(auto robot, flags.Int("robot", 0, 0, b.robots() - 1));
  ASTROCONV_RETURN_IF_ERROR(WriteLibsvmModel(b, static_cast<int>(robot), flags.Get("out")));
  std::printf("wrote robot %lld's model (%zu support vectors) to %s\n", robot,
              b.model(static_cast<int>(robot)).svm.coef.size(), flags.Get("out").c_str());
  return absl::OkStatus();
}

}  // namespace

// Model shards (train --shard) into the bundle one `train` would have made: every robot exactly
// once, all trained on this dataset with the same split, hyperparameters and features.
absl::Status Merge(const std::vector<std::string>& args) {
  Flags flags;
  const std::string cmd = "bundle merge";
  ASTROCONV_ASSIGN_OR_RETURN(
      const bool go_on,
      ParseOrHelp(
          cmd,
          "astroconv bundle merge --data DATASET --out BUNDLE [--wok-dir DIR] [--json] SHARD...",
          args,
          {{"data", true, "the dataset the shards were trained on"},
           {"out", true, "bundle to write"},
           BundleWokDirFlagSpec(),
           {"json", false, "print JSON"}},
          flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.Has("data") || !flags.Has("out") || flags.positional().empty()) {
    return absl::InvalidArgumentError("give --data DATASET, --out BUNDLE and the model shards");
  }
  ASTROCONV_ASSIGN_OR_RETURN(auto data, Dataset::Load(flags.Get("data")));
  ASTROCONV_ASSIGN_OR_RETURN(auto naming, NamingLayout(flags, data.header()));
  std::vector<RobotModel> models(static_cast<size_t>(data.robots()));
  std::vector<std::string> from(models.size());
  BundleInfo info;
  bool first = true;
  for (const std::string& path : flags.positional()) {
    ASTROCONV_ASSIGN_OR_RETURN(auto shard, LoadModelShard(path));
    const BundleInfo& i = shard.info;
    auto mismatch = [&](const char* what) {
      return absl::FailedPreconditionError(
          absl::StrFormat("%s: its %s differs from %s's", path, what, flags.positional()[0]));
    };
    if (i.training_checksum != data.OutcomeChecksum() || shard.dataset_runs != data.runs() ||
        shard.robots != data.robots()) {
      return absl::FailedPreconditionError(
          absl::StrFormat("%s was not trained on %s (outcome checksum %s, not %s)", path,
                          flags.Get("data"), i.training_checksum, data.OutcomeChecksum()));
    }
    if (first) {
      info = i;
      first = false;
    } else if (i.hyper.entries() != info.hyper.entries()) {
      return mismatch("hyperparameter table");
    } else if (i.features.set != info.features.set ||
               i.features.clearance_clip_mm != info.features.clearance_clip_mm) {
      return mismatch("feature set");
    } else if (IsStacked(i.features.set) &&
               (i.features.stack->pool_checksum != info.features.stack->pool_checksum ||
                i.features.stack->mlp.sizes != info.features.stack->mlp.sizes ||
                i.features.stack->mlp.params != info.features.stack->mlp.params)) {
      return mismatch("stacked MLP");
    } else if (i.training_runs != info.training_runs ||
               i.calibration_runs != info.calibration_runs) {
      return mismatch("calibration split");
    } else if (i.teachers != info.teachers || i.teacher_c != info.teacher_c ||
               i.teacher_epsilon != info.teacher_epsilon || i.teacher_fit != info.teacher_fit ||
               i.teacher_fit_runs != info.teacher_fit_runs ||
               i.teacher_fit_checksum != info.teacher_fit_checksum ||
               i.teacher_lambda != info.teacher_lambda) {
      return mismatch("distillation (teachers, fit, C, tube or ridge)");
    }
    for (size_t k = 0; k < shard.models.size(); ++k) {
      const size_t r = static_cast<size_t>(shard.first_robot) + k;
      if (!from[r].empty()) {
        return absl::FailedPreconditionError(
            absl::StrFormat("robot %d is in %s and in %s", r, from[r], path));
      }
      from[r] = path;
      models[r] = std::move(shard.models[k]);
    }
  }
  for (size_t r = 0; r < from.size(); ++r) {
    if (from[r].empty()) {
      return absl::FailedPreconditionError(absl::StrFormat("robot %d is in none of the shards", r));
    }
  }
  info.training_data = std::filesystem::absolute(flags.Get("data")).string();
  info.command = CommandLine();
  info.created_utc = UtcTimestamp();
  ASTROCONV_ASSIGN_OR_RETURN(auto bundle, BuildBundle(info, data, std::move(models), naming.get()));
  ASTROCONV_ASSIGN_OR_RETURN(auto reloaded, SaveServableBundle(bundle, flags.Get("out")));
  if (flags.Has("json")) {
    JsonWriter w;
    w.BeginObject()
        .Key("robots")
        .Int(reloaded->robots())
        .Key("shards")
        .Int(static_cast<int64_t>(flags.positional().size()))
        .Key("support_vectors")
        .Int(reloaded->support_vectors())
        .Key("bundle")
        .String(flags.Get("out"))
        .Key("bundle_checksum")
        .String(reloaded->checksum())
        .EndObject();
    std::printf("%s\n", w.str().c_str());
  } else {
    std::printf("merged %zu shards into %s: %d robots, %ld support vectors (%s)\n",
                flags.positional().size(), flags.Get("out").c_str(), reloaded->robots(),
                reloaded->support_vectors(), reloaded->checksum().c_str());
  }
  return absl::OkStatus();
}

// The served model's predictions on held-out runs against their simulated outcomes (issue 14).
absl::Status Score(const std::vector<std::string>& args) {
  Flags flags;
  const std::string cmd = "bundle score";
  ASTROCONV_ASSIGN_OR_RETURN(
      const bool go_on,
      ParseOrHelp(cmd,
                  "astroconv bundle score BUNDLE --data HELDOUT [--group N] [--decisions FILE.csv] "
                  "[--json]",
                  args,
                  {{"data", true, "held-out runs (astroconv simulate --out, another seed)"},
                   {"group", true, "runs a selection group (default 16)"},
                   {"decisions", true,
                    "write FILE.csv: run,robot,decision_value,probability,converged of every "
                    "held-out run and robot"},
                   {"json", false, "print JSON"}},
                  flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (flags.positional().size() != 1 || !flags.Has("data"))
    return absl::InvalidArgumentError("give BUNDLE and --data HELDOUT");
  ASTROCONV_ASSIGN_OR_RETURN(auto group, flags.Int("group", 16, 2, 1'000'000));
  ASTROCONV_ASSIGN_OR_RETURN(auto bundle, LoadServableBundle(flags.positional()[0]));
  ASTROCONV_ASSIGN_OR_RETURN(auto evaluator, FastEvaluator::Create(bundle));
  ASTROCONV_ASSIGN_OR_RETURN(auto heldout, Dataset::Load(flags.Get("data")));
  ASTROCONV_ASSIGN_OR_RETURN(auto s, ScoreBundle(*evaluator, heldout, static_cast<int>(group)));
  const SwarmRateAgreement& a = s.rate;
  if (flags.Has("decisions")) {
    ASTROCONV_RETURN_IF_ERROR(WriteFileAtomically(flags.Get("decisions"), [&](std::FILE* f) {
      std::fprintf(f, "run,robot,decision_value,probability,converged\n");
      const int n = bundle->robots();
      for (size_t k = 0; k < s.decisions.size(); ++k) {
        const int robot = static_cast<int>(k % static_cast<size_t>(n));
        std::fprintf(f, "%zu,%d,%.17g,%.17g,%d\n", k / static_cast<size_t>(n), robot,
                     s.decisions[k], evaluator->Probability(robot, s.decisions[k]), s.converged[k]);
      }
    }));
  }
  if (flags.Has("json")) {
    JsonWriter w;
    w.BeginObject()
        .Key("bundle")
        .String(flags.positional()[0])
        .Key("bundle_checksum")
        .String(bundle->checksum())
        .Key("support_vectors")
        .Int(bundle->support_vectors())
        .Key("training_runs")
        .Int(bundle->info().training_runs)
        .Key("data")
        .String(flags.Get("data"))
        .Key("runs")
        .Int(s.runs)
        .Key("rate_r")
        .Double(a.r)
        .Key("rate_r2")
        .Double(a.r2)
        .Key("rate_mae_pp")
        .Double(a.mae_pp)
        .Key("rate_bias_pp")
        .Double(a.bias_pp)
        .Key("rate_mae_constant_pp")
        .Double(a.mae_constant_pp)
        .Key("rate_sd_simulated_pp")
        .Double(a.sd_simulated_pp)
        .Key("rate_sd_predicted_pp")
        .Double(a.sd_predicted_pp)
        .Key("selection_groups")
        .Int(a.groups)
        .Key("selection_gain_pp")
        .Double(a.selection_gain_pp)
        .Key("oracle_gain_pp")
        .Double(a.oracle_gain_pp)
        .Key("ba_population_weighted")
        .Double(s.robots.ba)
        .Key("tpr")
        .Double(s.robots.tpr)
        .Key("tnr")
        .Double(s.robots.tnr)
        .Key("auc")
        .Double(s.robots.auc)
        .EndObject();
    std::printf("%s\n", w.str().c_str());
    return absl::OkStatus();
  }
  std::printf("%s on %d held-out runs of %s:\n", flags.positional()[0].c_str(), s.runs,
              flags.Get("data").c_str());
  std::printf("swarm rate: r %.3f (r2 %.3f), MAE %.2f pp (a constant: %.2f pp), bias %+.2f pp\n",
              a.r, a.r2, a.mae_pp, a.mae_constant_pp, a.bias_pp);
  std::printf("spread (sd): simulated %.2f pp, predicted %.2f pp\n", a.sd_simulated_pp,
              a.sd_predicted_pp);
  std::printf("best of %d runs, by prediction / by simulation: %+.2f / %+.2f pp (%d groups)\n",
              static_cast<int>(group), a.selection_gain_pp, a.oracle_gain_pp, a.groups);
  std::printf("per robot, mean over all %d: BA %.3f (TPR %.3f, TNR %.3f), AUC %.3f\n",
              bundle->robots(), s.robots.ba, s.robots.tpr, s.robots.tnr, s.robots.auc);
  return absl::OkStatus();
}

absl::Status BundleCommand(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::printf("usage: %s\n", kUsage);
    return args.empty() ? absl::InvalidArgumentError("") : absl::OkStatus();  // usage printed
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "inspect") return Inspect(rest);
  if (args[0] == "export-libsvm") return ExportLibsvm(rest);
  if (args[0] == "merge") return Merge(rest);
  if (args[0] == "score") return Score(rest);
  return absl::InvalidArgumentError(
      absl::StrFormat("unknown action '%s'\nusage: %s", args[0], kUsage));
}

}  // namespace astroconv::cli
