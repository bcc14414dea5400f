// astroconv render: draw one run (from a dataset, or simulated again from its seed).
#include <cstdio>
#include <cstdlib>
#include <optional>

#include "absl/strings/str_format.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "core/base/random.h"
#include "core/base/status_macros.h"
#include "core/data/dataset.h"
#include "core/sim/render.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv render (--data FILE | [--layout ...] [--scenario S] [--seed S]) [--run K] --out "
    "FILE.png|FILE.svg [--size PX]";

}  // namespace

absl::Status RenderCommand(const std::vector<std::string>& args) {
  std::vector<FlagSpec> specs = LayoutFlagSpecs();
  for (auto& s : SamplerFlagSpecs()) specs.push_back(s);
  for (auto& s : SimulatorFlagSpecs()) specs.push_back(s);
  for (FlagSpec s : std::vector<FlagSpec>{
           {"data", true, "dataset to take the run from"},
           {"run", true, "run index (default 0)"},
           {"seed", true, "without --data: simulate run K of this job seed (default 1)"},
           {"out", true, "picture to write: .png or .svg"},
           {"size", true, "picture size in pixels (default 1600)"},
       }) {
    specs.push_back(s);
  }
  Flags flags;
  const std::string cmd = "render";
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on, ParseOrHelp(cmd, kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.Has("out")) return absl::InvalidArgumentError("--out FILE.png|FILE.svg is required");
  ASTROCONV_ASSIGN_OR_RETURN(auto run_index, flags.Int("run", 0, 0, 100'000'000));
  ASTROCONV_ASSIGN_OR_RETURN(auto size, flags.Int("size", 1600, 200, 10000));
  RenderOptions options;
  options.size_px = static_cast<int>(size);
  RunRecord record;
  std::optional<FocalPlane> plane;
  if (flags.Has("data")) {
    ASTROCONV_ASSIGN_OR_RETURN(auto d, Dataset::Load(flags.Get("data"), /*allow_incomplete=*/true));
    if (run_index >= d.runs() || !d.done(static_cast<int>(run_index))) {
      return absl::InvalidArgumentError(
          absl::StrFormat("run %d is not in %s (%d runs)", run_index, flags.Get("data"), d.runs()));
    }
    ASTROCONV_ASSIGN_OR_RETURN(
        auto p, FocalPlane::FromBases(d.header().layout, d.header().bases, d.header().fiducials));
    plane = std::move(p);
    record = d.Run(static_cast<int>(run_index));
    const std::string& sp = d.header().simulator_params;
    options.collision.buffer_mm =
        JsonNumber(sp, "collision_buffer_mm", options.collision.buffer_mm);
    options.collision.fiducial_radius_mm =
        JsonNumber(sp, "fiducial_radius_mm", options.collision.fiducial_radius_mm);
    options.arms.alpha_mm = JsonNumber(sp, "alpha_len_mm", options.arms.alpha_mm);
    options.arms.beta_mm = JsonNumber(sp, "beta_len_mm", options.arms.beta_mm);
    options.title = absl::StrFormat("%s run %d (%s, %s)", flags.Get("data"), run_index,
                                    d.header().layout, ScenarioName(d.header().scenario));
  } else {
    ASTROCONV_ASSIGN_OR_RETURN(auto p, LayoutFromFlags(flags));
    plane = std::move(p);
    ASTROCONV_ASSIGN_OR_RETURN(auto params, SimulatorParamsFromFlags(flags));
    ASTROCONV_ASSIGN_OR_RETURN(auto so, SamplerOptionsFromFlags(flags));
    ASTROCONV_ASSIGN_OR_RETURN(auto seed, flags.UInt64("seed", 1));
    ASTROCONV_ASSIGN_OR_RETURN(auto sim, Simulator::Create(*plane, params));
    const TargetSampler sampler(*plane, params.arms, params.collision, sim.grid(), so);
    Rng rng(RunSeed(seed, static_cast<std::uint64_t>(run_index)));
    ASTROCONV_ASSIGN_OR_RETURN(auto assignment, sampler.Sample(rng));
    ASTROCONV_ASSIGN_OR_RETURN(auto result, sim.Run(assignment));
    record = MakeRunRecord(assignment, result);
    options.arms = params.arms;
    options.collision = params.collision;
    options.title = absl::StrFormat("%s, %s, seed %d, run %d: %s after %d steps", plane->name(),
                                    ScenarioName(so.scenario), seed, run_index,
                                    StopReasonName(result.stop_reason), result.steps);
  }
  ASTROCONV_RETURN_IF_ERROR(RenderRunToFile(*plane, record, options, flags.Get("out")));
  int converged = 0;
  for (auto c : record.converged) converged += c;
  std::printf("wrote %s: %d of %zu robots converged\n", flags.Get("out").c_str(), converged,
              record.converged.size());
  return absl::OkStatus();
}

}  // namespace astroconv::cli
