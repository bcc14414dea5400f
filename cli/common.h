// Pieces shared by the astroconv subcommands: the layout and simulator flags, error reporting
// and exit codes.
#ifndef ASTROCONV_CLI_COMMON_H_
#define ASTROCONV_CLI_COMMON_H_

#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/flags.h"
#include "core/base/json_writer.h"
#include "core/data/dataset.h"
#include "core/model/features.h"
#include "core/model/hyperparameters.h"
#include "core/model/model_bundle.h"
#include "core/plane/focal_plane.h"
#include "core/sim/simulator.h"
#include "core/sim/target_sampler.h"

namespace astroconv::cli {

// Exit codes: 0 success, 1 failure at run time (bad file, I/O), 2 bad command line,
// 130 interrupted (SIGINT/SIGTERM) with the work so far saved.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;
inline constexpr int kExitInterrupted = 130;

// --layout, --wok-dir, --robots.
std::vector<FlagSpec> LayoutFlagSpecs();
// --buffer-mm, --fiducial-radius-mm and the potential-field parameters.
std::vector<FlagSpec> SimulatorFlagSpecs();
// --scenario, --parity, --no-decollide.
std::vector<FlagSpec> SamplerFlagSpecs();

// --threads (worker threads, default all cores), --json, --quiet: the flags of every
// long-running job.
std::vector<FlagSpec> JobFlagSpecs();
// --threads in [1, 1024], default the number of cores.
absl::StatusOr<int> ThreadsFromFlags(const Flags& flags);
// --features paper|clearance and --clearance-clip MM (train, evaluate, tune;
// core/model/features.h).
std::vector<FlagSpec> FeatureFlagSpecs();

absl::StatusOr<FocalPlane> LayoutFromFlags(const Flags& flags);
// The layout a bundle was trained on: --layout/--robots when given, else the bundle's own by
// name (--wok-dir for sdss-v-apo). Error: INVALID_ARGUMENT when its robot count differs.
absl::StatusOr<FocalPlane> LayoutForBundle(const Flags& flags, const ModelBundle& bundle);
absl::StatusOr<SimulatorParams> SimulatorParamsFromFlags(const Flags& flags);
absl::StatusOr<SamplerOptions> SamplerOptionsFromFlags(const Flags& flags);
// The sampler options as stored in datasets.
std::string SamplerJson(const SamplerOptions& options, double r_max_mm);

// What train, evaluate and tune start from: a complete dataset, its layout, the feature builder
// of its scenario and --features, and the hyperparameters of --hyper (default: the paper's
// case I).
struct LearningInput {
  std::unique_ptr<Dataset> data;
  std::unique_ptr<FocalPlane> plane;
  std::unique_ptr<FeatureBuilder> features;
  FeatureOptions feature_options;
  HyperTable hyper;
};
// `offers_stack`: whether the command takes --stack (the stacked set); a command that does not
// (the pooled rows' commands) refuses --features stacked.
absl::StatusOr<LearningInput> LoadLearningInput(const Flags& flags, bool offers_stack = true);

// A number field of the flat JSON object a dataset's simulator parameters are stored as;
// `fallback` when absent.
double JsonNumber(const std::string& json, const std::string& key, double fallback);

// --wok-dir for the commands that write bundles (train, bundle merge).
FlagSpec BundleWokDirFlagSpec();
// The focal plane whose names a bundle of `header`'s dataset records: for an sdss-v-apo dataset
// SDSS-V's tables from --wok-dir (required), checked against the dataset by BuildBundle; null
// for lattice layouts. Error: INVALID_ARGUMENT when --wok-dir is missing or not wanted.
absl::StatusOr<std::unique_ptr<FocalPlane>> NamingLayout(const Flags& flags,
                                                         const DatasetHeader& header);

// Loads the bundle at `path` and makes the checks the server makes before it serves one (the
// fast evaluator's set-up), so that `bundle inspect`, `train` and `bundle merge` accept exactly
// the bundles astroconv-server accepts. Errors: the load error, or FAILED_PRECONDITION saying
// why the bundle cannot be served.
absl::StatusOr<std::shared_ptr<const ModelBundle>> LoadServableBundle(const std::string& path);
// Saves `bundle` to `path`, then LoadServableBundle(path); a bundle that fails the checks is
// removed, and the error says so (no unservable file is left behind).
absl::StatusOr<std::shared_ptr<const ModelBundle>> SaveServableBundle(const ModelBundle& bundle,
                                                                      const std::string& path);

// The one place a command's Status becomes the process's exit code: OK -> kExitOk, CANCELLED
// (interrupted, work saved) -> kExitInterrupted, INVALID_ARGUMENT (bad command line) ->
// kExitUsage, anything else -> kExitFailure. A failure's message is printed on stderr as
// "astroconv <command>: <message>" (none when it is empty: the command already said why).
int ExitCode(const std::string& command, const absl::Status& status);

// "stop_reasons": {"all_converged": n, "deadlock": n, "time_limit": n}, a job's runs by
// StopReason (simulate's and dataset summary's JSON).
void WriteStopReasons(JsonWriter& w, const long (&reasons)[3]);

// The process's command line, for provenance.
std::string CommandLine();
void SetCommandLine(int argc, char** argv);

// Writes `path` through `path`.tmp, renamed into place once `write` has filled it and it closed
// cleanly, so an interrupted command never leaves a truncated file under `path`. Errors:
// PERMISSION_DENIED when the temporary file cannot be opened, DATA_LOSS when closing or renaming
// fails.
absl::Status WriteFileAtomically(const std::string& path,
                                 const std::function<void(std::FILE*)>& write);

// Splits a command's arguments into `flags`; prints help for --help and returns false (the
// command stops there, successfully). Error: INVALID_ARGUMENT, the message followed by a line
// "usage: <usage>".
absl::StatusOr<bool> ParseOrHelp(const std::string& command, const std::string& usage,
                                 const std::vector<std::string>& args,
                                 const std::vector<FlagSpec>& specs, Flags& flags);

}  // namespace astroconv::cli

#endif  // ASTROCONV_CLI_COMMON_H_
