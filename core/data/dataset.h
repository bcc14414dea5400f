// Datasets of labelled coordination runs: for every run the targets, parities and which robots
// converged, plus the provenance needed to reproduce them (layout, scenario, simulator and
// sampler parameters, seed). Stored as HDF5 (readable by h5py and astronomy tools); the byte
// layout and checksums are documented in docs/DATASET.md.
//
// Files are written run by run into preallocated arrays, with a per-run "done" flag and
// checksum, so an interrupted job keeps every finished run and can be resumed. Every read
// verifies the header checksum and each run's checksum.
#ifndef ASTROCONV_CORE_DATA_DATASET_H_
#define ASTROCONV_CORE_DATA_DATASET_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/plane/geometry.h"
#include "core/plane/robot.h"
#include "core/sim/run_record.h"
#include "core/sim/simulator.h"
#include "core/sim/target_sampler.h"

namespace astroconv {

inline constexpr int kDatasetFormatVersion = 1;
inline constexpr char kDatasetFormatName[] = "astroconv-dataset";

struct DatasetHeader {
  std::string layout;
  Scenario scenario = Scenario::kConstrained;
  Parity constrained_parity = Parity::kClockwise;
  std::uint64_t seed = 0;
  int runs = 0;
  // A shard of a larger job (deploy/slurm): this file's run k is run first_run + k of the job,
  // simulated with RunSeed(seed, first_run + k). 0 for whole jobs (not written then).
  int first_run = 0;
  std::vector<Vec2> bases;
  std::vector<Vec2> fiducials;
  // JSON objects describing how the runs were made (empty "{}" for imported outcomes).
  std::string simulator_params = "{}";
  std::string sampler = "{}";
  // "astroconv-simulate", or "import" for outcomes of another planner.
  std::string source = "astroconv-simulate";
  // The command line that made the file (provenance only; not compared on resume).
  std::string created_by;

  int robots() const { return static_cast<int>(bases.size()); }
  // Checksum of every field but created_by.
  std::uint64_t Checksum() const;
  // OK when `other` describes the same job (all fields but created_by); otherwise
  // FAILED_PRECONDITION naming the first field that differs.
  absl::Status SameJob(const DatasetHeader& other) const;
};

class DatasetWriter {
 public:
  // Creates `path` for `header.runs` runs. Error: ALREADY_EXISTS when the file exists and
  // !overwrite; INTERNAL/PERMISSION_DENIED style errors from the file system, named.
  static absl::StatusOr<std::unique_ptr<DatasetWriter>> Create(const std::string& path,
                                                               const DatasetHeader& header,
                                                               bool overwrite);
  // Opens an existing file to continue the job `expected` describes. Runs whose done flag is
  // set and whose checksum verifies are kept; others are to be (re)done. Errors: NOT_FOUND,
  // DATA_LOSS for a corrupt file, FAILED_PRECONDITION when the file is another job.
  static absl::StatusOr<std::unique_ptr<DatasetWriter>> OpenForResume(
      const std::string& path, const DatasetHeader& expected);

  ~DatasetWriter();
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  // Which runs are already complete.
  const std::vector<bool>& done() const { return done_; }
  // Outcome hashes of the complete runs (0 for others).
  const std::vector<std::uint64_t>& outcome_hashes() const { return outcome_hashes_; }

  // Writes run `index` and marks it done (after its data, so a crash never leaves a run marked
  // done with partial data). Not thread-safe: one writer thread.
  absl::Status Write(int index, const RunRecord& run);
  // Pushes buffered data to the file.
  absl::Status Flush();
  absl::Status Close();

 private:
  struct Handles;
  DatasetWriter();
  std::unique_ptr<Handles> h_;
  std::string path_;
  int robots_ = 0;
  std::vector<bool> done_;
  std::vector<std::uint64_t> outcome_hashes_;
};

// A whole dataset in memory, verified.
class Dataset {
 public:
  // Reads and verifies `path`. Errors: NOT_FOUND; DATA_LOSS for a truncated or corrupt file
  // (naming the bad field or run); FAILED_PRECONDITION for an incomplete job unless
  // allow_incomplete (then only complete runs are usable: see done()).
  static absl::StatusOr<Dataset> Load(const std::string& path, bool allow_incomplete = false);

  // A dataset built in memory (import): all runs complete.
  static absl::StatusOr<Dataset> FromRuns(DatasetHeader header, std::vector<RunRecord> runs);
  // Writes the whole dataset to `path` (overwrite as in DatasetWriter::Create).
  absl::Status Save(const std::string& path, bool overwrite) const;

  const DatasetHeader& header() const { return header_; }
  int runs() const { return header_.runs; }
  int robots() const { return header_.robots(); }
  bool done(int run) const { return done_[static_cast<size_t>(run)] != 0; }
  int completed_runs() const;
  // The complete runs among the first `limit` (all runs when limit < 0 or beyond them), ascending.
  std::vector<int> CompleteRuns(int limit = -1) const;

  Vec2 target(int run, int robot) const { return targets_[Index(run, robot)]; }
  Parity parity(int run, int robot) const {
    return static_cast<Parity>(parity_[Index(run, robot)]);
  }
  bool converged(int run, int robot) const { return converged_[Index(run, robot)] != 0; }
  const RunRecord Run(int run) const;
  std::int32_t steps(int run) const { return steps_[static_cast<size_t>(run)]; }
  StopReason stop_reason(int run) const {
    return static_cast<StopReason>(stop_[static_cast<size_t>(run)]);
  }
  std::int32_t collisions(int run) const { return collisions_[static_cast<size_t>(run)]; }
  std::int32_t progressing(int run) const { return progressing_[static_cast<size_t>(run)]; }

  // Over complete runs.
  double MeanConvergence() const;
  std::string OutcomeChecksum() const;

 private:
  size_t Index(int run, int robot) const {
    return static_cast<size_t>(run) * static_cast<size_t>(robots()) + static_cast<size_t>(robot);
  }

  DatasetHeader header_;
  std::vector<Vec2> targets_;
  std::vector<std::uint8_t> parity_;
  std::vector<std::uint8_t> converged_;
  std::vector<std::int32_t> arrival_;
  std::vector<float> final_alpha_;
  std::vector<float> final_beta_;
  std::vector<std::int32_t> steps_;
  std::vector<std::uint8_t> stop_;
  std::vector<std::int32_t> collisions_;
  std::vector<std::int32_t> progressing_;
  std::vector<std::uint8_t> done_;
  std::vector<std::uint64_t> outcome_hash_;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_DATA_DATASET_H_
