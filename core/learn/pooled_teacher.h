// A distillation teacher trained on the pooled rows of equivalent robots (issue 14 §2; the probe
// in docs/RESULTS.md, "Pooling equivalent robots"). The planner's rules do not change under
// translation, so the interior robots of a focal plane (six neighbours, each with six, one in
// each 60-degree direction) share one problem once their features are relative: the robot's
// target offset from its base, its neighbours' offsets from theirs in direction order, and the
// six pairs' closest approaches along the free paths (the approach features, same clip). One RBF
// SVM fitted to rows of all of them learns from ~300 times the rows a per-robot model sees in the
// same runs. Its support vectors are other robots' neighbourhoods, so it is not served: it
// teaches the per-robot students (`astroconv train --teacher POOL`), whose support vectors are
// their own runs, as a bundle teacher does.
//
// Its rows: core/model/pooled_rows.h.
#ifndef ASTROCONV_CORE_LEARN_POOLED_TEACHER_H_
#define ASTROCONV_CORE_LEARN_POOLED_TEACHER_H_

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/parallel_runner.h"
#include "core/data/dataset.h"
#include "core/learn/mlp.h"
#include "core/learn/svm_training.h"
#include "core/model/features.h"
#include "core/model/pooled_rows.h"
#include "core/model/svm.h"

namespace astroconv {

// RunRows of run `run` of `data` (its targets and parities).
void DatasetRunRows(const PooledNeighbourhoods& pool, const Dataset& data, int run, double* out);

// What learns the pooled rows: libsvm's RBF C-SVC (a sample of them: its training grows with
// the square of the rows), or a multilayer perceptron (core/learn/mlp.h) that takes them all.
enum class PooledModel { kSvm, kMlp };
std::string_view PooledModelName(PooledModel m);
absl::StatusOr<PooledModel> ParsePooledModel(std::string_view name);

struct PooledTrainParams {
  PooledModel model = PooledModel::kSvm;
  PoolScope scope = PoolScope::kInterior;
  SvmParams svm;  // sigma, C, omega_1, tolerance, cache
  MlpParams mlp;  // layers, epochs, batch, learning rate (seed: `seed`)
  // Pooled rows drawn (uniformly, without replacement) from runs x robots; 0: all of them.
  int rows = 50000;
  std::uint64_t seed = 1;
  // MLP: the last runs of the training runs that pick the epoch (their rows are not fitted);
  // 0: one in 30, at least one.
  int validation_runs = 0;
  // MLP: hears each epoch as it ends (may be empty; the CLI's progress lines).
  std::function<void(int epoch, const MlpEpoch&)> on_epoch;
  // MLP: runs the halves of each batch (a quiet runner: thousands of calls an epoch).
  ParallelRunner step_runner = SequentialRunner;
};

struct PooledTeacher {
  // Provenance and the layout it applies to.
  Scenario scenario = Scenario::kConstrained;
  FeatureSet set = FeatureSet::kApproach;
  double clip_mm = 1.0;
  ParityEncoding encoding;
  ArmLengths arms;
  double buffer_mm = 0.0;
  std::vector<Vec2> bases;  // every robot's, to check a dataset's layout
  PoolScope scope = PoolScope::kInterior;
  std::vector<int> robots;   // the robots it covers
  std::vector<int> ordered;  // each one's Ordered(): 7 ids a robot (-1 none), in robots' order
  int training_runs = 0;
  std::string training_checksum;  // the dataset's outcome checksum
  int rows = 0;
  std::uint64_t seed = 1;
  PooledModel model = PooledModel::kSvm;
  int dimension = 0;
  // The SVM: decision(x) = sum_k coef_k exp(-gamma |x - sv_k|^2) - rho, > 0 converges.
  double sigma = 1.0, c = 1.0, omega1 = 1.0;
  double gamma = 1.0;
  double rho = 0.0;
  std::vector<double> coef;
  std::vector<double> sv;  // coef.size() x dimension, row-major
  // The MLP: decision(x) = its logit (log-odds of converging), > 0 converges.
  Mlp mlp;
  int epochs = 0, batch = 0, best_epoch = 0, validation_runs = 0;
  double learning_rate = 0.0, validation_logloss = 0.0, validation_auc = 0.0;

  // FNV-1a of the file's bytes before its checksum line (set by Save and Load).
  std::string checksum;
};

// Trains on `params.rows` rows drawn from `runs` x the interior robots (all of them when there
// are fewer). Errors: INVALID_ARGUMENT when the features have no approach set, the plane has no
// interior robot, or `runs` is empty; libsvm's parameter errors.
absl::StatusOr<PooledTeacher> TrainPooledTeacher(const Dataset& data, const FocalPlane& plane,
                                                 const FeatureBuilder& features,
                                                 const std::vector<int>& runs,
                                                 const PooledTrainParams& params,
                                                 const ParallelRunner& runner);

// Whether `data` (and its features' arms and buffer) is of the teacher's layout, scenario and
// arms. Errors: INVALID_ARGUMENT naming what differs.
absl::Status CheckPooledTeacherApplies(const PooledTeacher& teacher, const Dataset& data,
                                       const FeatureOptions& data_options);
// The features the teacher's rows are built from, on `plane`: the data's arms and buffer, the
// teacher's set, clip, parity and encoding.
FeatureBuilder PooledFeatureBuilder(const PooledTeacher& teacher, const FocalPlane& plane,
                                    const FeatureOptions& data_options);

// Decision values for `runs` of `data`, run-major (runs.size() x data.robots()); NaN for robots
// the teacher does not cover. `features` from PooledFeatureBuilder on data's plane.
// Errors: CheckPooledTeacherApplies's; INVALID_ARGUMENT when the features are not the teacher's
// or the plane's interior robots (or their neighbours' order) are not the teacher's.
absl::StatusOr<std::vector<double>> PooledDecisions(
    const PooledTeacher& teacher, const FocalPlane& plane, const FeatureBuilder& features,
    const Dataset& data, const std::vector<int>& runs, const ParallelRunner& runner);

// The file (docs/LEARNING.md, "Pooled teachers"): a text header of "key value" lines, a "data"
// line, the arrays (bases, robots, their ordered neighbourhoods, then the SVM's coefficients and
// support vectors as little-endian doubles, or the MLP's parameters as little-endian floats),
// and a "checksum HEX" line over the bytes before it. Format version 1 holds an SVM of the
// interior robots (what its readers know); version 2 adds the "model" and "scope" keys. Errors: the
// I/O's; on Load DATA_LOSS for a checksum that does not match or a truncated file, INVALID_ARGUMENT
// for a file that is not a pooled teacher.
absl::Status SavePooledTeacher(PooledTeacher& teacher, const std::string& path);
absl::StatusOr<PooledTeacher> LoadPooledTeacher(const std::string& path);
// Whether `path` starts like a pooled teacher file (for commands that take bundles or pools).
bool IsPooledTeacherFile(const std::string& path);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_POOLED_TEACHER_H_
