// astroconv simulate: many coordination runs in parallel, written to a dataset as they finish.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <thread>

#include "absl/strings/str_format.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/progress.h"
#include "core/base/checksum.h"
#include "core/base/json_writer.h"
#include "core/base/random.h"
#include "core/base/status_macros.h"
#include "core/data/dataset.h"
#include "core/plan/assignment_file.h"
#include "core/sim/job.h"
#include "core/sim/simulator.h"
#include "core/sim/target_sampler.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv simulate --scenario constrained|generalized --runs N --seed S [--out FILE "
    "[--resume|--overwrite]] [--first-run K] [--threads T] [--layout ...] [--json] [--trajectory "
    "FILE.csv]\n"
    "       astroconv simulate --assignment FILE.csv [--out FILE [--resume|--overwrite]] "
    "[--scenario ...] [--json] ...";

std::atomic<bool> g_interrupted{false};

extern "C" void OnSignal(int) { g_interrupted.store(true); }

// Reads --assignment and checks every assignment (reach, static collisions at the target poses)
// as the sampler's decollide would; the scenario is --scenario's when given, else constrained
// when every parity of the file is the same. Errors name the file, the assignment and the robot.
absl::StatusOr<AssignmentFile> LoadGivenAssignments(const Flags& flags, const FocalPlane& plane,
                                                    const SimulatorParams& params,
                                                    const PoseGrid& grid, SamplerOptions& options) {
  const std::string path = flags.Get("assignment");
  ASTROCONV_ASSIGN_OR_RETURN(auto file, ReadAssignmentCsv(path, plane, options.constrained_parity));
  const Parity first = file.assignments[0].parity[0];
  bool one_parity = true;
  for (const Assignment& a : file.assignments) {
    for (Parity p : a.parity) one_parity &= p == first;
  }
  if (!flags.Has("scenario"))
    options.scenario = one_parity ? Scenario::kConstrained : Scenario::kGeneralized;
  if (options.scenario == Scenario::kConstrained) {
    if (!one_parity) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s: the constrained scenario needs one parity for every robot, "
                          "and the file's parities differ",
                          path));
    }
    options.constrained_parity = first;
  }
  for (size_t k = 0; k < file.assignments.size(); ++k) {
    if (auto s = CheckAssignment(file.assignments[k], plane, params.arms, params.collision, grid);
        !s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s: assignment %d: %s", path, file.candidates[k], s.message()));
    }
  }
  return file;
}

// What identifies a job of given assignments (compared on --resume): the file and a checksum of
// the assignments it holds.
std::string GivenJson(const AssignmentFile& file, const std::string& path) {
  Fnv1a64 h;
  for (size_t k = 0; k < file.assignments.size(); ++k) {
    h.UpdateValue(file.candidates[k]);
    for (const Vec2& t : file.assignments[k].targets) {
      h.UpdateValue(t.x);
      h.UpdateValue(t.y);
    }
    for (Parity p : file.assignments[k].parity) h.UpdateValue(static_cast<std::uint8_t>(p));
  }
  JsonWriter w;
  w.BeginObject()
      .Key("assignment_file")
      .String(std::filesystem::absolute(path).string())
      .Key("assignments")
      .Int(static_cast<int64_t>(file.assignments.size()))
      .Key("assignment_checksum")
      .String(h.Hex())
      .EndObject();
  return w.str();
}

struct Finished {
  int index;
  absl::StatusOr<RunRecord> record;
};

absl::Status WriteTrajectory(const Simulator& sim, const Assignment& assignment,
                             const std::string& path, absl::StatusOr<RunResult>& result) {
  std::ofstream out(path);
  if (!out) return absl::PermissionDeniedError(absl::StrFormat("%s: cannot write", path));
  out << "step,robot_id,alpha_deg,beta_deg\n";
  const double step_deg = sim.grid().step_deg();
  result = sim.Run(assignment, [&](int step, const std::vector<GridPose>& poses) {
    for (size_t i = 0; i < poses.size(); ++i) {
      out << absl::StrFormat("%d,%d,%.1f,%.1f\n", step, i, poses[i].alpha * step_deg,
                             poses[i].beta * step_deg);
    }
  });
  if (!out) return absl::DataLossError(absl::StrFormat("%s: write failed", path));
  return absl::OkStatus();
}

// The dataset header of the job (compared on --resume).
DatasetHeader JobHeader(const FocalPlane& plane, const Simulator& sim,
                        const SamplerOptions& sampler_options, const TargetSampler& sampler,
                        std::uint64_t seed, long long runs, long long first_run,
                        const AssignmentFile* given, const std::string& assignment_path) {
  DatasetHeader header;
  header.layout = plane.name();
  header.scenario = sampler_options.scenario;
  header.constrained_parity = sampler_options.constrained_parity;
  header.seed = seed;
  header.runs = static_cast<int>(runs);
  header.first_run = static_cast<int>(first_run);
  for (const auto& r : plane.robots()) header.bases.push_back(r.base);
  for (const auto& f : plane.fiducials()) header.fiducials.push_back(f.position);
  header.simulator_params = sim.ParamsJson();
  header.sampler = SamplerJson(sampler_options, sampler.r_max_mm());
  if (given) {
    header.seed = 0;
    header.source = "assignment";
    header.sampler = GivenJson(*given, assignment_path);
  }
  header.created_by = CommandLine();
  return header;
}

// Simulates the `pending` runs on `threads` threads and records each as it finishes (in `stats`,
// and in `writer`, flushed after every batch: a killed job loses only the runs in flight). Stops
// early on SIGINT/SIGTERM (the runs done are kept) or on the first failure, which it returns.
absl::Status RunPendingRuns(const std::vector<int>& pending, int threads, const Simulator& sim,
                            const TargetSampler& sampler, std::uint64_t seed, long long first_run,
                            const AssignmentFile* given, DatasetWriter* writer,
                            std::vector<RunSummary>& stats, long& done_count, bool show_progress) {
  absl::Status failure;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::mutex mu;
  std::condition_variable cv;
  std::deque<Finished> finished;
  std::atomic<size_t> next{0};
  std::atomic<bool> stop{false};
  // The workers to start, fixed before any starts: workers_left (under mu) counts down as they
  // end, and a worker can end before the last one is started (short runs: the first worker took
  // them all), so the loop must not read it (it did, and started fewer workers than it counted:
  // the loop below then waited for ever).
  const int n_workers =
      static_cast<int>(std::min<size_t>(static_cast<size_t>(threads), pending.size()));
  int workers_left = n_workers;
  std::vector<std::thread> workers;
  for (int t = 0; t < n_workers; ++t) {
    workers.emplace_back([&] {
      while (!stop.load() && !g_interrupted.load()) {
        const size_t k = next.fetch_add(1);
        if (k >= pending.size()) break;
        const int index = pending[k];
        absl::StatusOr<RunRecord> record =
            SimulateJobRun(sim, sampler, seed, first_run, index,
                           given ? &given->assignments[static_cast<size_t>(index)] : nullptr);
        std::lock_guard<std::mutex> lock(mu);
        finished.push_back({index, std::move(record)});
        cv.notify_one();
      }
      std::lock_guard<std::mutex> lock(mu);
      --workers_left;
      cv.notify_one();
    });
  }

  Progress progress("simulate", static_cast<long>(stats.size()), done_count,
                    show_progress && !pending.empty());
  while (true) {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait_for(lock, std::chrono::milliseconds(200),
                [&] { return !finished.empty() || workers_left == 0; });
    std::deque<Finished> batch;
    batch.swap(finished);
    const bool all_stopped = workers_left == 0;
    lock.unlock();
    for (Finished& f : batch) {
      if (!f.record.ok()) {
        if (failure.ok())
          failure =
              absl::Status(f.record.status().code(),
                           absl::StrFormat("run %d: %s", f.index, f.record.status().message()));
        stop.store(true);
        continue;
      }
      if (writer) {
        if (auto s = writer->Write(f.index, *f.record); !s.ok()) {
          if (failure.ok()) failure = s;
          stop.store(true);
          continue;
        }
      }
      stats[static_cast<size_t>(f.index)] = SummarizeRun(*f.record);
      ++done_count;
    }
    // Every finished run goes to the file at once: a killed job loses only the runs in flight.
    if (writer && !batch.empty()) {
      if (auto s = writer->Flush(); !s.ok() && failure.ok()) failure = s;
    }
    progress.Update(done_count);
    if (all_stopped && batch.empty()) break;
  }
  for (auto& t : workers) t.join();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (writer) {
    if (auto s = writer->Close(); !s.ok() && failure.ok()) failure = s;
  }
  progress.Finish(done_count);
  return failure;
}

// The summary on stdout: one JSON object with --json, else a few lines.
void PrintSummary(const Flags& flags, const JobSummary& summary, const FocalPlane& plane,
                  Scenario scenario, const DatasetHeader& header, std::uint64_t seed,
                  long long first_run, int threads, const AssignmentFile* given,
                  long this_invocation, double seconds) {
  const int robots = plane.robot_count();
  const size_t n_runs = static_cast<size_t>(summary.runs);
  const std::string out = flags.Get("out");
  const double mean = summary.mean_convergence;
  const long collisions = summary.collisions;
  const long* reasons = summary.stop_reasons;
  const double progressing_share = summary.progressing_share;
  const std::string& checksum = summary.outcome_checksum;
  if (flags.Has("json")) {
    JsonWriter w;
    w.BeginObject()
        .Key("runs")
        .Int(static_cast<int64_t>(n_runs))
        .Key("robots")
        .Int(robots)
        .Key("scenario")
        .String(ScenarioName(scenario))
        .Key("mean_convergence")
        .Double(mean)
        .Key("collisions")
        .Int(collisions)
        .Key("seconds")
        .Double(seconds)
        .Key("outcome_checksum")
        .String(checksum)
        .Key("layout")
        .String(plane.name())
        .Key("seed")
        .UInt(header.seed)
        .Key("first_run")
        .Int(first_run)
        .Key("threads")
        .Int(threads)
        .Key("runs_this_invocation")
        .Int(this_invocation)
        .Key("runs_per_second")
        .Double(seconds > 0 ? static_cast<double>(this_invocation) / seconds : 0.0)
        .Key("non_converged_progressing_share")
        .Double(progressing_share);
    WriteStopReasons(w, summary.stop_reasons);
    w.Key("source").String(header.source);
    if (given) {
      w.Key("assignment_file").String(flags.Get("assignment"));
      w.Key("candidates").BeginArray();
      for (long long c : given->candidates) w.Int(c);
      w.EndArray();
    }
    if (!out.empty()) w.Key("out").String(out);
    w.EndObject();
    std::printf("%s\n", w.str().c_str());
  } else {
    std::printf(
        "simulated %zu %s runs on %s (%d robots), seed %llu, in %.1f s (%.1f runs/s, %d threads)\n",
        n_runs, std::string(ScenarioName(scenario)).c_str(), plane.name().c_str(), robots,
        static_cast<unsigned long long>(seed), seconds,
        seconds > 0 ? static_cast<double>(this_invocation) / seconds : 0.0, threads);
    std::printf(
        "mean convergence %.4f; collisions %ld; stops: %ld all converged, %ld deadlock, %ld time "
        "limit\n",
        mean, collisions, reasons[0], reasons[1], reasons[2]);
    std::printf("non-converged robots still progressing at the end: %.2f%%\n",
                100.0 * progressing_share);
    std::printf("outcome checksum %s%s\n", checksum.c_str(),
                out.empty() ? "" : (" -> " + out).c_str());
  }
}

}  // namespace

absl::Status SimulateCommand(const std::vector<std::string>& args) {
  std::vector<FlagSpec> specs = LayoutFlagSpecs();
  for (auto& s : SamplerFlagSpecs()) specs.push_back(s);
  for (auto& s : SimulatorFlagSpecs()) specs.push_back(s);
  for (FlagSpec s : std::vector<FlagSpec>{
           {"runs", true, "number of runs (default 100)"},
           {"seed", true, "job seed; run k uses a seed derived from (seed, k) (default 1)"},
           {"first-run", true,
            "simulate runs first-run .. first-run + runs - 1 of the job (a shard; default 0)"},
           {"out", true, "dataset file to write (HDF5); without it only the summary is printed"},
           {"resume", false, "continue an interrupted job in --out (same flags)"},
           {"overwrite", false, "replace an existing --out file"},
           {"threads", true, "worker threads (default: all cores)"},
           {"json", false, "print one JSON summary object on stdout"},
           {"trajectory", true,
            "with --runs 1: write every step as step,robot_id,alpha_deg,beta_deg"},
           {"assignment", true,
            "simulate the assignments of this CSV (robot_id,x_mm,y_mm[,parity][,candidate|run_id]; "
            "core/plan/assignment_file.h) instead of random ones: one run each, in candidate "
            "order"},
           {"verify-collisions", false, "check every robot pair after every step (slow)"},
           {"quiet", false, "no progress output"},
       }) {
    specs.push_back(s);
  }
  Flags flags;
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on, ParseOrHelp("simulate", kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  const std::string cmd = "simulate";
  if (!flags.positional().empty()) {
    return absl::InvalidArgumentError("unexpected argument '" + flags.positional()[0] + "'");
  }
  ASTROCONV_ASSIGN_OR_RETURN(auto plane, LayoutFromFlags(flags));
  ASTROCONV_ASSIGN_OR_RETURN(auto params, SimulatorParamsFromFlags(flags));
  params.verify_every_step = flags.Has("verify-collisions");
  ASTROCONV_ASSIGN_OR_RETURN(auto sampler_options, SamplerOptionsFromFlags(flags));
  ASTROCONV_ASSIGN_OR_RETURN(auto runs, flags.Int("runs", 100, 1, 100'000'000));
  auto seed = flags.UInt64("seed", 1);
  ASTROCONV_ASSIGN_OR_RETURN(auto first_run, flags.Int("first-run", 0, 0, 100'000'000));
  if (!seed.ok()) return seed.status();
  ASTROCONV_ASSIGN_OR_RETURN(auto threads, ThreadsFromFlags(flags));
  if (flags.Has("resume") && flags.Has("overwrite")) {
    return absl::InvalidArgumentError("--resume and --overwrite exclude each other");
  }
  if ((flags.Has("resume") || flags.Has("overwrite")) && !flags.Has("out")) {
    return absl::InvalidArgumentError("--resume and --overwrite need --out");
  }
  ASTROCONV_ASSIGN_OR_RETURN(auto sim, Simulator::Create(plane, params));
  // Given assignments (a planner's): read, checked as the sampler's would be, one run each.
  std::optional<AssignmentFile> given;
  if (flags.Has("assignment")) {
    for (const char* f : {"runs", "seed", "first-run"}) {
      if (flags.Has(f)) {
        return absl::InvalidArgumentError(
            absl::StrFormat("--%s does not go with --assignment (the file gives the runs)", f));
      }
    }
    ASTROCONV_ASSIGN_OR_RETURN(
        auto file, LoadGivenAssignments(flags, plane, params, sim.grid(), sampler_options));
    given = std::move(file);
    runs = static_cast<long long>(given->assignments.size());
  }
  if (flags.Has("trajectory") && runs != 1) {
    return absl::InvalidArgumentError(given ? "--trajectory needs a file of one assignment"
                                            : "--trajectory needs --runs 1");
  }
  const TargetSampler sampler(plane, params.arms, params.collision, sim.grid(), sampler_options);

  const DatasetHeader header =
      JobHeader(plane, sim, sampler_options, sampler, *seed, runs, first_run,
                given ? &*given : nullptr, flags.Get("assignment"));

  const size_t n_runs = static_cast<size_t>(runs);
  std::vector<RunSummary> stats(n_runs);
  std::unique_ptr<DatasetWriter> writer;
  const std::string out = flags.Get("out");
  if (!out.empty()) {
    if (flags.Has("resume") && std::filesystem::exists(out)) {
      ASTROCONV_ASSIGN_OR_RETURN(auto existing, Dataset::Load(out, /*allow_incomplete=*/true));
      if (auto s = existing.header().SameJob(header); !s.ok()) {
        return absl::FailedPreconditionError(
            absl::StrFormat("%s: %s; resume with the flags of the original job", out, s.message()));
      }
      for (size_t i = 0; i < n_runs; ++i) {
        if (existing.done(static_cast<int>(i)))
          stats[i] = SummarizeRun(existing.Run(static_cast<int>(i)));
      }
      ASTROCONV_ASSIGN_OR_RETURN(auto w, DatasetWriter::OpenForResume(out, header));
      writer = std::move(w);
    } else {
      ASTROCONV_ASSIGN_OR_RETURN(auto w,
                                 DatasetWriter::Create(out, header, flags.Has("overwrite")));
      writer = std::move(w);
    }
  }

  std::vector<int> pending;
  for (size_t i = 0; i < n_runs; ++i) {
    if (!stats[i].done) pending.push_back(static_cast<int>(i));
  }
  const long already = static_cast<long>(n_runs - pending.size());
  const auto start = std::chrono::steady_clock::now();
  if (flags.Has("trajectory")) {
    ASTROCONV_ASSIGN_OR_RETURN(
        const Assignment assignment,
        JobAssignment(sampler, *seed, first_run, 0, given ? &given->assignments[0] : nullptr));
    absl::StatusOr<RunResult> result = absl::UnknownError("not run");
    ASTROCONV_RETURN_IF_ERROR(WriteTrajectory(sim, assignment, flags.Get("trajectory"), result));
    if (!result.ok()) return result.status();
    const RunRecord record = MakeRunRecord(assignment, *result);
    if (writer) {
      ASTROCONV_RETURN_IF_ERROR(writer->Write(0, record));
    }
    stats[0] = SummarizeRun(record);
    pending.clear();
  }
  // Runs already in the file and the trajectory's run (done above) count as done.
  long done_count = static_cast<long>(n_runs - pending.size());

  const absl::Status failure =
      RunPendingRuns(pending, threads, sim, sampler, *seed, first_run, given ? &*given : nullptr,
                     writer.get(), stats, done_count, !flags.Has("quiet"));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!failure.ok()) return failure;
  if (done_count < static_cast<long>(n_runs)) {
    return absl::CancelledError(absl::StrFormat(
        "interrupted with %ld of %zu runs done%s", done_count, n_runs,
        out.empty()
            ? ""
            : absl::StrFormat("; they are saved in %s: continue with the same command and --resume",
                              out)));
  }

  const JobSummary summary = SummarizeJob(stats, plane.robot_count());
  PrintSummary(flags, summary, plane, sampler_options.scenario, header, *seed, first_run, threads,
               given ? &*given : nullptr, static_cast<long>(n_runs) - already, seconds);
  const long collisions = summary.collisions;
  if (collisions > 0) {
    return absl::InternalError(absl::StrFormat(
        "%ld robot collisions in the simulated runs (a simulator defect)", collisions));
  }
  return absl::OkStatus();
}

}  // namespace astroconv::cli
