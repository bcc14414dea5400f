#include "cli/common.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <system_error>
#include <thread>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/base/json_writer.h"
#include "core/base/status_macros.h"
#include "core/eval/fast_evaluator.h"
#include "core/learn/pooled_teacher.h"
#include "core/model/pooled_rows.h"

namespace astroconv::cli {
namespace {
std::string g_command_line;
}  // namespace

std::vector<FlagSpec> LayoutFlagSpecs() {
  return {
      {"layout", true, "sdss-v-487 (default), sdss-v-apo (needs --wok-dir) or hex-N"},
      {"wok-dir", true,
       "folder with SDSS-V's wokCoords.csv, positionerTable.csv, fiducialCoords.csv"},
      {"robots", true, "N: an N-robot hexagonal layout (same as --layout hex-N)"},
  };
}

std::vector<FlagSpec> SimulatorFlagSpecs() {
  return {
      {"buffer-mm", true, "collision buffer radius of the beta arm (default 2.0)"},
      {"fiducial-radius-mm", true, "fiducial radius (default 1.5)"},
      {"repulsion-gain", true, "potential-field repulsion gain (default 0.01)"},
      {"repulsion-range-mm", true, "clearance below which repulsion acts (default 1.0)"},
      {"arrived-attraction", true,
       "attraction factor of robots that reached their target (default 0.1)"},
      {"deadlock-window", true,
       "steps without any robot getting closer that end a run (default 200)"},
      {"max-steps", true, "time limit of a run in steps (default 10000)"},
  };
}

std::vector<FlagSpec> SamplerFlagSpecs() {
  return {
      {"scenario", true, "constrained (one parity for all robots; default) or generalized"},
      {"parity", true, "the parity of every robot in the constrained scenario: 0 (default) or 1"},
      {"no-decollide", false, "allow target poses that collide (default: resample them)"},
  };
}

std::vector<FlagSpec> JobFlagSpecs() {
  return {
      {"threads", true, "worker threads (default: all cores)"},
      {"json", false, "print one JSON object"},
      {"quiet", false, "no progress output"},
  };
}

std::vector<FlagSpec> FeatureFlagSpecs() {
  return {
      {"features", true,
       "feature set: paper (eq. cons/gen, default), clearance (paper + target-pose clearances), "
       "approach (paper + closest approaches along the free paths), ring (approach + each "
       "neighbour's closest approach to its other neighbours) or stacked (the logit of the "
       "--stack MLP)"},
      {"stack", true,
       "with --features stacked: the all-robot pooled MLP whose logit of each robot's pooled row "
       "is its feature (astroconv pool train --model mlp --robots all, on runs other than "
       "these; its clip is the rows')"},
      {"clearance-clip", true,
       "clearance features are clipped to [0, MM], approach and ring features to [-4, MM] "
       "(default 1 = the "
       "simulator's repulsion range)"},
  };
}

absl::StatusOr<int> ThreadsFromFlags(const Flags& flags) {
  const long long cores = std::max(1u, std::thread::hardware_concurrency());
  ASTROCONV_ASSIGN_OR_RETURN(auto threads, flags.Int("threads", cores, 1, 1024));
  return static_cast<int>(threads);
}

absl::StatusOr<FocalPlane> LayoutFromFlags(const Flags& flags) {
  std::string layout = flags.Get("layout", "sdss-v-487");
  if (flags.Has("robots")) {
    if (flags.Has("layout")) {
      return absl::InvalidArgumentError("give either --layout or --robots, not both");
    }
    ASTROCONV_ASSIGN_OR_RETURN(auto n, flags.Int("robots", 0, 1, 1'000'000));
    layout = absl::StrFormat("hex-%d", n);
  }
  if (flags.Has("wok-dir") && layout != "sdss-v-apo") {
    return absl::InvalidArgumentError("--wok-dir is only used with --layout sdss-v-apo");
  }
  return MakeLayout(layout, flags.Get("wok-dir"));
}

absl::StatusOr<FocalPlane> LayoutForBundle(const Flags& flags, const ModelBundle& bundle) {
  ASTROCONV_ASSIGN_OR_RETURN(auto plane,
                             flags.Has("layout") || flags.Has("robots")
                                 ? LayoutFromFlags(flags)
                                 : MakeLayout(bundle.info().layout, flags.Get("wok-dir")));
  if (plane.robot_count() != bundle.robots()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("the bundle is for %d robots (%s); the layout has %d", bundle.robots(),
                        bundle.info().layout, plane.robot_count()));
  }
  return plane;
}

absl::StatusOr<SimulatorParams> SimulatorParamsFromFlags(const Flags& flags) {
  SimulatorParams p;
  auto buffer = flags.Double("buffer-mm", p.collision.buffer_mm, 0.01, 10.0);
  auto fid = flags.Double("fiducial-radius-mm", p.collision.fiducial_radius_mm, 0.0, 10.0);
  auto gain = flags.Double("repulsion-gain", p.repulsion_gain, 0.0, 100.0);
  auto range = flags.Double("repulsion-range-mm", p.repulsion_range_mm, 0.01, 20.0);
  auto arrived = flags.Double("arrived-attraction", p.arrived_attraction_factor, 1e-6, 1.0);
  auto window = flags.Int("deadlock-window", p.deadlock_window_steps, 1, 1'000'000);
  auto max_steps = flags.Int("max-steps", p.max_steps, 1, 10'000'000);
  for (const absl::Status& s : {buffer.status(), fid.status(), gain.status(), range.status(),
                                arrived.status(), window.status(), max_steps.status()}) {
    if (!s.ok()) return s;
  }
  p.collision.buffer_mm = *buffer;
  p.collision.fiducial_radius_mm = *fid;
  p.repulsion_gain = *gain;
  p.repulsion_range_mm = *range;
  p.arrived_attraction_factor = *arrived;
  p.deadlock_window_steps = static_cast<int>(*window);
  p.max_steps = static_cast<int>(*max_steps);
  return p;
}

absl::StatusOr<SamplerOptions> SamplerOptionsFromFlags(const Flags& flags) {
  SamplerOptions o;
  ASTROCONV_ASSIGN_OR_RETURN(auto scenario, ParseScenario(flags.Get("scenario", "constrained")));
  o.scenario = scenario;
  if (flags.Has("parity")) {
    if (o.scenario != Scenario::kConstrained) {
      return absl::InvalidArgumentError("--parity only applies to the constrained scenario");
    }
    ASTROCONV_ASSIGN_OR_RETURN(auto parity, ParseParity(flags.Get("parity")));
    o.constrained_parity = parity;
  }
  o.decollide = !flags.Has("no-decollide");
  return o;
}

std::string SamplerJson(const SamplerOptions& options, double r_max_mm) {
  JsonWriter w;
  w.BeginObject()
      .Key("decollide")
      .Bool(options.decollide)
      .Key("r_max_mm")
      .Double(r_max_mm)
      .Key("max_draws_per_robot")
      .Int(options.max_draws_per_robot)
      .Key("max_restarts")
      .Int(options.max_restarts)
      .EndObject();
  return w.str();
}

absl::StatusOr<LearningInput> LoadLearningInput(const Flags& flags, bool offers_stack) {
  LearningInput in;
  ASTROCONV_ASSIGN_OR_RETURN(auto data, Dataset::Load(flags.Get("data")));
  in.data = std::make_unique<Dataset>(std::move(data));
  const DatasetHeader& h = in.data->header();
  ASTROCONV_ASSIGN_OR_RETURN(auto plane, FocalPlane::FromBases(h.layout, h.bases, h.fiducials));
  in.plane = std::make_unique<FocalPlane>(std::move(plane));
  if (flags.Has("features")) {
    ASTROCONV_ASSIGN_OR_RETURN(auto set, ParseFeatureSet(flags.Get("features")));
    in.feature_options.set = set;
  }
  // The collision buffer the runs were simulated with: the clearance features use it, and the
  // bundle records it (a kaiju-style configuration must name the same).
  in.feature_options.collision.buffer_mm =
      JsonNumber(h.simulator_params, "collision_buffer_mm", in.feature_options.collision.buffer_mm);
  ASTROCONV_ASSIGN_OR_RETURN(
      auto clip, flags.Double("clearance-clip", in.feature_options.clearance_clip_mm, 0.01, 100.0));
  in.feature_options.clearance_clip_mm = clip;
  const bool stacked = IsStacked(in.feature_options.set);
  if (stacked && !offers_stack)
    return absl::InvalidArgumentError("pooled rows need --features approach or ring");
  if (flags.Has("stack") != stacked)
    return absl::InvalidArgumentError("--features stacked and --stack POOL go together");
  std::unique_ptr<PooledTeacher> pool;
  if (stacked) {
    if (flags.Has("clearance-clip"))
      return absl::InvalidArgumentError(
          "--clearance-clip: the stacked set's rows take the --stack MLP's clip");
    auto loaded = LoadPooledTeacher(flags.Get("stack"));
    if (!loaded.ok())
      return absl::Status(loaded.status().code(),
                          absl::StrFormat("--stack: %s", loaded.status().message()));
    pool = std::make_unique<PooledTeacher>(*std::move(loaded));
    const std::string path = flags.Get("stack");
    if (pool->model != PooledModel::kMlp || pool->scope != PoolScope::kAll ||
        pool->set != FeatureSet::kApproach) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "--stack %s: a %s pool of the %s robots on %s features; the stacked set takes an MLP of "
          "all robots on approach features (pool train --model mlp --robots all --features "
          "approach)",
          path, PooledModelName(pool->model), PoolScopeName(pool->scope),
          FeatureSetName(pool->set)));
    }
    const ParityEncoding def;
    if (pool->encoding.clockwise != def.clockwise ||
        pool->encoding.counter_clockwise != def.counter_clockwise)
      return absl::InvalidArgumentError(
          absl::StrFormat("--stack %s: its parity encoding is not the default", path));
    if (absl::Status s = CheckPooledTeacherApplies(*pool, *in.data, in.feature_options); !s.ok())
      return absl::Status(s.code(), absl::StrFormat("--stack %s: %s", path, s.message()));
    // On its own training runs the MLP's logits are fitted, not predicted: the SVMs would learn
    // a signal the held-out runs do not have.
    if (pool->training_checksum == in.data->OutcomeChecksum())
      return absl::InvalidArgumentError(absl::StrFormat(
          "--stack %s was trained on these runs (outcome checksum %s): train the SVMs on "
          "other runs",
          path, pool->training_checksum));
    in.feature_options.clearance_clip_mm = pool->clip_mm;
    in.feature_options.stack =
        std::make_shared<const StackedMlp>(StackedMlp{pool->mlp, pool->checksum});
  }
  in.features = std::make_unique<FeatureBuilder>(*in.plane, h.scenario == Scenario::kGeneralized,
                                                 ParityEncoding{}, in.feature_options);
  if (stacked) {
    const std::string path = flags.Get("stack");
    if (absl::Status s = in.features->CheckStacked(); !s.ok())
      return absl::InvalidArgumentError(absl::StrFormat("--stack %s: %s", path, s.message()));
    const PooledNeighbourhoods& rows = *in.features->pooled_rows();
    if (rows.robots() != pool->robots || rows.OrderedIds() != pool->ordered)
      return absl::InvalidArgumentError(absl::StrFormat(
          "--stack %s: its robots or their neighbours' order differ from this layout's", path));
  }
  // The paper's tables were tuned for its features; the stacked set's one feature has the
  // probe's omega_1 1 and sigma 1 for every NT (docs/RESULTS.md, "Stacking").
  in.hyper = stacked ? HyperTable({{6, Hyper{1.0, 1.0, 0}}}) : HyperTable::PaperCaseI(h.scenario);
  if (flags.Has("hyper")) {
    ASTROCONV_ASSIGN_OR_RETURN(auto hyper, HyperTable::ReadCsv(flags.Get("hyper")));
    in.hyper = std::move(hyper);
  }
  return in;
}

double JsonNumber(const std::string& json, const std::string& key, double fallback) {
  const std::string needle = "\"" + key + "\":";
  const auto pos = json.find(needle);
  if (pos == std::string::npos) return fallback;
  return std::strtod(json.c_str() + pos + needle.size(), nullptr);
}

FlagSpec BundleWokDirFlagSpec() {
  return {"wok-dir", true,
          "sdss-v-apo datasets: the folder of SDSS-V's wokCoords.csv, positionerTable.csv and "
          "fiducialCoords.csv (kaiju's python/kaiju/etc/), whose positioner and hole ids the "
          "bundle records"};
}

absl::StatusOr<std::unique_ptr<FocalPlane>> NamingLayout(const Flags& flags,
                                                         const DatasetHeader& header) {
  if (header.layout != "sdss-v-apo") {
    if (flags.Has("wok-dir")) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "--wok-dir is only used with sdss-v-apo datasets; this one is %s", header.layout));
    }
    return std::unique_ptr<FocalPlane>();
  }
  if (!flags.Has("wok-dir")) {
    return absl::InvalidArgumentError(
        "the dataset is of the real wok (sdss-v-apo): give --wok-dir DIR, the folder of SDSS-V's "
        "wokCoords.csv, positionerTable.csv and fiducialCoords.csv (SDSS's kaiju repository, "
        "python/kaiju/etc/), so that the bundle records the positioner and hole ids");
  }
  ASTROCONV_ASSIGN_OR_RETURN(auto plane, FocalPlane::LoadSdssWok(flags.Get("wok-dir")));
  return std::make_unique<FocalPlane>(std::move(plane));
}

absl::StatusOr<std::shared_ptr<const ModelBundle>> LoadServableBundle(const std::string& path) {
  ASTROCONV_ASSIGN_OR_RETURN(auto loaded, ModelBundle::Load(path));
  auto bundle = std::make_shared<const ModelBundle>(std::move(loaded));
  auto evaluator = FastEvaluator::Create(bundle);
  if (!evaluator.ok()) {
    return absl::Status(evaluator.status().code(), absl::StrFormat("%s cannot be served: %s", path,
                                                                   evaluator.status().message()));
  }
  return bundle;
}

absl::StatusOr<std::shared_ptr<const ModelBundle>> SaveServableBundle(const ModelBundle& bundle,
                                                                      const std::string& path) {
  ASTROCONV_RETURN_IF_ERROR(bundle.Save(path));
  auto servable = LoadServableBundle(path);
  if (!servable.ok()) {
    std::error_code ignored;
    std::filesystem::remove(path, ignored);
    return absl::Status(servable.status().code(),
                        absl::StrFormat("%s (the file was removed)", servable.status().message()));
  }
  return servable;
}

void WriteStopReasons(JsonWriter& w, const long (&reasons)[3]) {
  w.Key("stop_reasons").BeginObject();
  for (int r = 0; r < 3; ++r) w.Key(StopReasonName(static_cast<StopReason>(r))).Int(reasons[r]);
  w.EndObject();
}

int ExitCode(const std::string& command, const absl::Status& status) {
  if (status.ok()) return kExitOk;
  if (!status.message().empty()) {
    std::fprintf(stderr, "astroconv %s: %s\n", command.c_str(),
                 std::string(status.message()).c_str());
  }
  switch (status.code()) {
    case absl::StatusCode::kCancelled:
      return kExitInterrupted;
    case absl::StatusCode::kInvalidArgument:
      return kExitUsage;
    default:
      return kExitFailure;
  }
}

std::string CommandLine() { return g_command_line; }

void SetCommandLine(int argc, char** argv) {
  std::vector<std::string> parts(argv, argv + argc);
  g_command_line = absl::StrJoin(parts, " ");
}

absl::StatusOr<bool> ParseOrHelp(const std::string& command, const std::string& usage,
                                 const std::vector<std::string>& args,
                                 const std::vector<FlagSpec>& specs, Flags& flags) {
  for (const auto& a : args) {
    if (a == "--help" || a == "-h") {
      std::printf("usage: %s\n\nflags:\n%s", usage.c_str(), FlagHelp(specs).c_str());
      return false;
    }
  }
  auto parsed = Flags::Parse(command, args, specs);
  if (!parsed.ok()) {
    return absl::Status(parsed.status().code(),
                        absl::StrFormat("%s\nusage: %s", parsed.status().message(), usage));
  }
  flags = *std::move(parsed);
  return true;
}

absl::Status WriteFileAtomically(const std::string& path,
                                 const std::function<void(std::FILE*)>& write) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "w");
  if (f == nullptr) return absl::PermissionDeniedError(absl::StrFormat("%s: cannot write", path));
  write(f);
  const bool ok = std::fclose(f) == 0;
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0)
    return absl::DataLossError(absl::StrFormat("%s: write failed", path));
  return absl::OkStatus();
}

}  // namespace astroconv::cli
