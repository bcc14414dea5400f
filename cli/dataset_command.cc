// astroconv dataset summary|export|import: look into datasets and move outcomes in and out as CSV.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>

#include "absl/strings/str_format.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "core/base/csv.h"
#include "core/base/json_writer.h"
#include "core/base/status_macros.h"
#include "core/data/dataset.h"
#include "core/sim/job.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv dataset summary FILE [--json]\n"
    "       astroconv dataset export --data FILE --csv OUT\n"
    "       astroconv dataset import [--layout ...] --csv FILE --out DATASET [--overwrite]\n"
    "       astroconv dataset merge --out DATASET [--overwrite] [--json] SHARD...";

absl::Status Summary(const std::vector<std::string>& args) {
  Flags flags;
  ASTROCONV_ASSIGN_OR_RETURN(
      const bool go_on, ParseOrHelp("dataset summary", "astroconv dataset summary FILE [--json]",
                                    args, {{"json", false, "print JSON"}}, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (flags.positional().size() != 1)
    return absl::InvalidArgumentError("give exactly one dataset FILE");
  const std::string path = flags.positional()[0];
  ASTROCONV_ASSIGN_OR_RETURN(auto d, Dataset::Load(path, /*allow_incomplete=*/true));
  // The completed runs' collisions, stop reasons and progressing share (an interrupted job's
  // file may hold fewer than its runs).
  std::vector<RunSummary> done;
  for (int i = 0; i < d.runs(); ++i) {
    if (d.done(i)) done.push_back(SummarizeRun(d.Run(i)));
  }
  const JobSummary summary = SummarizeJob(done, d.robots());
  const long collisions = summary.collisions;
  const long* reasons = summary.stop_reasons;
  const auto& h = d.header();
  if (flags.Has("json")) {
    JsonWriter w;
    w.BeginObject()
        .Key("file")
        .String(path)
        .Key("format_version")
        .Int(kDatasetFormatVersion)
        .Key("layout")
        .String(h.layout)
        .Key("scenario")
        .String(ScenarioName(h.scenario))
        .Key("robots")
        .Int(d.robots())
        .Key("fiducials")
        .Int(static_cast<int64_t>(h.fiducials.size()))
        .Key("runs")
        .Int(d.runs())
        .Key("completed_runs")
        .Int(d.completed_runs())
        .Key("seed")
        .UInt(h.seed)
        .Key("source")
        .String(h.source)
        .Key("mean_convergence")
        .Double(d.MeanConvergence())
        .Key("collisions")
        .Int(collisions)
        .Key("non_converged_progressing_share")
        .Double(summary.progressing_share);
    WriteStopReasons(w, summary.stop_reasons);
    w.Key("outcome_checksum")
        .String(d.OutcomeChecksum())
        .Key("simulator_params")
        .Raw(h.simulator_params.empty() ? "{}" : h.simulator_params)
        .Key("sampler")
        .Raw(h.sampler.empty() ? "{}" : h.sampler)
        .Key("created_by")
        .String(h.created_by)
        .EndObject();
    std::printf("%s\n", w.str().c_str());
    return absl::OkStatus();
  }
  std::printf("%s: astroconv dataset v%d, %s, %s scenario, %d robots, %zu fiducials\n",
              path.c_str(), kDatasetFormatVersion, h.layout.c_str(),
              std::string(ScenarioName(h.scenario)).c_str(), d.robots(), h.fiducials.size());
  std::printf("runs %d of %d complete, seed %llu, source %s\n", d.completed_runs(), d.runs(),
              static_cast<unsigned long long>(h.seed), h.source.c_str());
  std::printf(
      "mean convergence %.4f, collisions %ld; stops: %ld all converged, %ld deadlock, %ld time "
      "limit\n",
      d.MeanConvergence(), collisions, reasons[0], reasons[1], reasons[2]);
  std::printf("outcome checksum %s\n", d.OutcomeChecksum().c_str());
  std::printf("simulator %s\nsampler %s\nmade by: %s\n", h.simulator_params.c_str(),
              h.sampler.c_str(), h.created_by.c_str());
  return absl::OkStatus();
}

// Shards of one job (simulate --first-run, deploy/slurm) into the whole job's dataset: the same
// runs in the same order, so the same outcome checksum as a single-process run.
absl::Status Merge(const std::vector<std::string>& args) {
  Flags flags;
  const std::string cmd = "dataset merge";
  ASTROCONV_ASSIGN_OR_RETURN(
      const bool go_on,
      ParseOrHelp(cmd, "astroconv dataset merge --out DATASET [--overwrite] [--json] SHARD...",
                  args,
                  {{"out", true, "dataset to write"},
                   {"overwrite", false, "replace --out"},
                   {"json", false, "print JSON"}},
                  flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.Has("out") || flags.positional().empty()) {
    return absl::InvalidArgumentError("give --out DATASET and at least one shard");
  }
  // Every shard once (complete, or Load refuses it), ordered, checked to be one contiguous job.
  // Together they hold what the merged file will: the whole job, as `train` loads it.
  struct Shard {
    std::string path;
    DatasetHeader header;
    std::unique_ptr<Dataset> data;
  };
  std::vector<Shard> shards;
  for (const std::string& path : flags.positional()) {
    ASTROCONV_ASSIGN_OR_RETURN(auto d, Dataset::Load(path));
    shards.push_back({path, d.header(), std::make_unique<Dataset>(std::move(d))});
  }
  std::sort(shards.begin(), shards.end(),
            [](const Shard& a, const Shard& b) { return a.header.first_run < b.header.first_run; });
  int next = 0;
  for (const Shard& sh : shards) {
    DatasetHeader h = sh.header;
    h.runs = shards[0].header.runs;
    h.first_run = shards[0].header.first_run;
    if (auto st = h.SameJob(shards[0].header); !st.ok()) {
      return absl::FailedPreconditionError(absl::StrFormat(
          "%s is not a shard of the same job as %s (%s)", sh.path, shards[0].path, st.message()));
    }
    if (sh.header.first_run != next) {
      return absl::FailedPreconditionError(
          absl::StrFormat("runs %d..%d are missing (the next shard, %s, starts at run %d)", next,
                          sh.header.first_run - 1, sh.path, sh.header.first_run));
    }
    next += sh.header.runs;
  }
  DatasetHeader merged = shards[0].header;
  merged.runs = next;
  merged.first_run = 0;
  merged.created_by = CommandLine();
  ASTROCONV_ASSIGN_OR_RETURN(
      auto writer, DatasetWriter::Create(flags.Get("out"), merged, flags.Has("overwrite")));
  for (const Shard& sh : shards) {
    for (int k = 0; k < sh.data->runs(); ++k) {
      ASTROCONV_RETURN_IF_ERROR(writer->Write(sh.header.first_run + k, sh.data->Run(k)));
    }
  }
  ASTROCONV_RETURN_IF_ERROR(writer->Close());
  ASTROCONV_ASSIGN_OR_RETURN(auto out, Dataset::Load(flags.Get("out")));
  if (flags.Has("json")) {
    JsonWriter w;
    w.BeginObject()
        .Key("runs")
        .Int(out.runs())
        .Key("shards")
        .Int(static_cast<int64_t>(shards.size()))
        .Key("outcome_checksum")
        .String(out.OutcomeChecksum())
        .Key("out")
        .String(flags.Get("out"))
        .EndObject();
    std::printf("%s\n", w.str().c_str());
  } else {
    std::printf("merged %zu shards into %s: %d runs, outcome checksum %s\n", shards.size(),
                flags.Get("out").c_str(), out.runs(), out.OutcomeChecksum().c_str());
  }
  return absl::OkStatus();
}

absl::Status Export(const std::vector<std::string>& args) {
  Flags flags;
  ASTROCONV_ASSIGN_OR_RETURN(
      const bool go_on,
      ParseOrHelp("dataset export", "astroconv dataset export --data FILE --csv OUT", args,
                  {{"data", true, "dataset to read"}, {"csv", true, "CSV file to write"}}, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.Has("data") || !flags.Has("csv"))
    return absl::InvalidArgumentError("--data and --csv are required");
  ASTROCONV_ASSIGN_OR_RETURN(auto d, Dataset::Load(flags.Get("data")));
  std::ofstream out(flags.Get("csv"));
  if (!out) return absl::PermissionDeniedError(flags.Get("csv") + ": cannot write");
  out << "run_id,robot_id,x_mm,y_mm,parity,converged\n";
  for (int i = 0; i < d.runs(); ++i) {
    for (int k = 0; k < d.robots(); ++k) {
      const Vec2 t = d.target(i, k);
      // %.17g: the doubles read back bit for bit, so an import has the same outcome checksum.
      out << absl::StrFormat("%d,%d,%.17g,%.17g,%d,%d\n", i, k, t.x, t.y,
                             static_cast<int>(d.parity(i, k)), d.converged(i, k) ? 1 : 0);
    }
  }
  if (!out) return absl::DataLossError("write failed");
  std::printf("wrote %d runs x %d robots to %s (outcome checksum %s)\n", d.runs(), d.robots(),
              flags.Get("csv").c_str(), d.OutcomeChecksum().c_str());
  return absl::OkStatus();
}

absl::Status Import(const std::vector<std::string>& args) {
  std::vector<FlagSpec> specs = LayoutFlagSpecs();
  specs.push_back({"csv", true, "rows run_id,robot_id,x_mm,y_mm,parity,converged"});
  specs.push_back({"out", true, "dataset to write"});
  specs.push_back({"overwrite", false, "replace an existing --out"});
  specs.push_back({"scenario", true,
                   "constrained or generalized (default: constrained when every parity is equal)"});
  Flags flags;
  const std::string cmd = "dataset import";
  ASTROCONV_ASSIGN_OR_RETURN(
      const bool go_on,
      ParseOrHelp(cmd, "astroconv dataset import [--layout ...] --csv FILE --out DATASET", args,
                  specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.Has("csv") || !flags.Has("out"))
    return absl::InvalidArgumentError("--csv and --out are required");
  ASTROCONV_ASSIGN_OR_RETURN(auto plane, LayoutFromFlags(flags));
  ASTROCONV_ASSIGN_OR_RETURN(auto table, internal::ReadCsv(flags.Get("csv")));
  int cols[6];
  const char* names[6] = {"run_id", "robot_id", "x_mm", "y_mm", "parity", "converged"};
  for (int c = 0; c < 6; ++c) {
    ASTROCONV_ASSIGN_OR_RETURN(auto col, table.Column(names[c]));
    cols[c] = col;
  }
  const int robots = plane.robot_count();
  const ArmLengths arms;
  std::map<long long, RunRecord> runs;
  std::map<long long, std::vector<int>> first_line;  // per run, the line of each robot's row
  auto bad = [&](size_t row, const std::string& what) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s:%d: %s", table.path, table.line_numbers[row], what));
  };
  for (size_t row = 0; row < table.rows.size(); ++row) {
    auto run_id = table.Integer(row, cols[0]);
    auto robot = table.Integer(row, cols[1]);
    auto x = table.Number(row, cols[2]);
    auto y = table.Number(row, cols[3]);
    auto parity = table.Integer(row, cols[4]);
    auto conv = table.Integer(row, cols[5]);
    for (const absl::Status& s : {run_id.status(), robot.status(), x.status(), y.status(),
                                  parity.status(), conv.status()}) {
      if (!s.ok()) return s;
    }
    if (*run_id < 0) return bad(row, "run_id must be >= 0");
    if (*robot < 0 || *robot >= robots)
      return bad(row, absl::StrFormat("robot_id %d is not in layout %s (0..%d)", *robot,
                                      plane.name(), robots - 1));
    if (*parity != 0 && *parity != 1) return bad(row, "parity must be 0 or 1");
    if (*conv != 0 && *conv != 1) return bad(row, "converged must be 0 or 1");
    const Vec2 target{*x, *y};
    if (!IsReachable(arms, plane.robot(static_cast<int>(*robot)).base, target)) {
      return bad(row,
                 absl::StrFormat("target (%.3f, %.3f) is out of robot %d's reach", *x, *y, *robot));
    }
    RunRecord& r = runs[*run_id];
    std::vector<int>& lines = first_line[*run_id];
    if (r.targets.empty()) {
      r.targets.resize(static_cast<size_t>(robots));
      r.parity.resize(static_cast<size_t>(robots));
      r.converged.resize(static_cast<size_t>(robots));
      lines.assign(static_cast<size_t>(robots), 0);
    }
    const size_t k = static_cast<size_t>(*robot);
    if (lines[k] != 0)
      return bad(row, absl::StrFormat("robot %d appears twice in run %d (first on line %d)", *robot,
                                      *run_id, lines[k]));
    lines[k] = table.line_numbers[row];
    r.targets[k] = target;
    r.parity[k] = static_cast<Parity>(*parity);
    r.converged[k] = static_cast<std::uint8_t>(*conv);
  }
  if (runs.empty()) return absl::InvalidArgumentError(flags.Get("csv") + ": no rows");
  bool one_parity = true;
  const Parity p0 = runs.begin()->second.parity[0];
  for (auto& [id, lines] : first_line) {
    for (size_t k = 0; k < lines.size(); ++k) {
      if (lines[k] == 0) {
        return absl::InvalidArgumentError(
            absl::StrFormat("%s: run %d has no row for robot %d", table.path, id, k));
      }
      if (runs[id].parity[k] != p0) one_parity = false;
    }
  }
  DatasetHeader header;
  header.layout = plane.name();
  ASTROCONV_ASSIGN_OR_RETURN(
      auto scenario,
      ParseScenario(flags.Get("scenario", one_parity ? "constrained" : "generalized")));
  if (scenario == Scenario::kConstrained && !one_parity) {
    return absl::InvalidArgumentError("--scenario constrained, but the parities differ");
  }
  header.scenario = scenario;
  header.constrained_parity = p0;
  for (const auto& r : plane.robots()) header.bases.push_back(r.base);
  for (const auto& f : plane.fiducials()) header.fiducials.push_back(f.position);
  header.source = "import";
  header.created_by = CommandLine();
  std::vector<RunRecord> records;
  for (auto& [id, r] : runs) records.push_back(std::move(r));
  ASTROCONV_ASSIGN_OR_RETURN(auto d, Dataset::FromRuns(std::move(header), std::move(records)));
  ASTROCONV_RETURN_IF_ERROR(d.Save(flags.Get("out"), flags.Has("overwrite")));
  std::printf("imported %d runs x %d robots into %s (mean convergence %.4f, outcome checksum %s)\n",
              d.runs(), robots, flags.Get("out").c_str(), d.MeanConvergence(),
              d.OutcomeChecksum().c_str());
  return absl::OkStatus();
}

}  // namespace

absl::Status DatasetCommand(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::printf("usage: %s\n", kUsage);
    return args.empty() ? absl::InvalidArgumentError("") : absl::OkStatus();  // usage printed
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "summary") return Summary(rest);
  if (args[0] == "export") return Export(rest);
  if (args[0] == "import") return Import(rest);
  if (args[0] == "merge") return Merge(rest);
  return absl::InvalidArgumentError(
      absl::StrFormat("unknown action '%s'\nusage: %s", args[0], kUsage));
}

}  // namespace astroconv::cli
