// The versioned model artefact: everything needed to predict which robots converge, and where it
// came from. One binary file (docs/BUNDLE.md): format version, layout (robot bases), scenario,
// parity encoding, hyperparameters, per robot its feature order, scaling, RBF SVM and Platt
// calibration, the provenance of the training data, and a checksum verified on load.
//
// Support vectors are rows of the training runs: the bundle stores each referenced run's
// targets and parities once, and each model's support vectors as indices into that table.
#ifndef ASTROCONV_CORE_MODEL_MODEL_BUNDLE_H_
#define ASTROCONV_CORE_MODEL_MODEL_BUNDLE_H_

#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/model/features.h"
#include "core/model/hyperparameters.h"
#include "core/model/robot_model.h"
#include "core/plane/assignment.h"
#include "core/plane/focal_plane.h"
#include "core/plane/geometry.h"
#include "core/plane/robot.h"

namespace astroconv {

// Version 2 added the feature set (paper or clearance); version 1 files are read as "paper".
// Version 3 added the layout's names and fiducials (LayoutNames); older files have none.
// Version 4 added the distillation (BundleInfo::teachers, teacher_c, teacher_epsilon).
// Version 5 added how a student was fitted (teacher_fit and the ridge's fields); a version 4
// distilled bundle reads as "svr".
// Version 6 added the stacked feature set and its MLP (FeatureOptions::stack). Save writes 6
// for stacked bundles and 5 for the others, which builds that know version 5 read too.
inline constexpr std::uint32_t kBundleFormatVersion = 6;

// What a real focal plane names: per robot its SDSS-V positioner id and hole id (empty vectors
// for lattice layouts), and the fiducials (fixed obstacles; names empty when unknown).
struct LayoutNames {
  std::vector<std::int32_t> positioner_ids;  // empty, or one per robot, unique and > 0
  std::vector<std::string> hole_ids;         // as many as positioner_ids
  std::vector<Fiducial> fiducials;

  bool named() const { return !positioner_ids.empty(); }
};

struct BundleInfo {
  std::string layout;
  Scenario scenario = Scenario::kConstrained;
  ParityEncoding encoding;
  // The feature set, its clearance clip and the collision buffer the clearances use.
  FeatureOptions features;
  HyperTable hyper;
  // How the sigmoids were fitted.
  std::string calibration = "platt-on-held-out-runs";
  std::string training_data;      // the dataset's path when trained
  std::string training_checksum;  // its outcome checksum
  std::int32_t training_runs = 0;
  std::int32_t calibration_runs = 0;
  std::string command;
  std::string created_utc;
  // Distilled models (`train --teacher`, core/learn/trainer.h DistillRobot): the teacher
  // bundles' checksums and the SVR's C and tube; no teachers: fitted to the outcomes.
  std::vector<std::string> teachers;
  double teacher_c = 0.0;
  double teacher_epsilon = 0.0;
  // How the students were fitted: "svr" (DistillRobot: C and tube above) or "ridge"
  // (RidgeDistillRobot: the fit runs' count, their dataset's outcome checksum and the ridge);
  // empty when not distilled.
  std::string teacher_fit;
  std::int32_t teacher_fit_runs = 0;
  std::string teacher_fit_checksum;
  double teacher_lambda = 0.0;
};

// The served precision of a bundle's models, so that the serving evaluator can store them
// compactly and still compute exactly what libsvm computes on the exported model:
// - coefficients are float values (relative 6e-8);
// - support-vector features (scaled to [-1, 1]) are multiples of 2^-14, i.e. int16 / 16384: a
//   target coordinate to 1.4 um (44.8 mm span / 32768), far below the fibre positioning error.
// Build and Load round the coefficients; SupportVectorFeatures rounds the features. Queries are
// never rounded.
inline double ServedPrecision(double v) { return static_cast<double>(static_cast<float>(v)); }
inline constexpr double kFeatureQuantum = 1.0 / 16384.0;
inline double ServedFeature(double v) { return std::nearbyint(v * 16384.0) * kFeatureQuantum; }

// What Build reads of the training data (core/learn/bundle_builder.h gives it a dataset's):
// the layout's robot bases, and the targets and parities of the runs support vectors refer to.
struct SupportVectorRuns {
  std::vector<Vec2> bases;
  std::function<Vec2(int run, int robot)> target;
  std::function<Parity(int run, int robot)> parity;
};

class ModelBundle {
 public:
  // Assembles a bundle from models trained on `training` (their sv_rows are run indices of it).
  // Error: INVALID_ARGUMENT unless there is one model per robot, in robot order, and `names`
  // has none or one per robot (unique positive positioner ids).
  static absl::StatusOr<ModelBundle> Build(BundleInfo info, const SupportVectorRuns& training,
                                           std::vector<RobotModel> models, LayoutNames names = {});

  absl::Status Save(const std::string& path) const;
  // Errors: NOT_FOUND; DATA_LOSS naming the field for a truncated or corrupt file (the
  // checksum is verified first); FAILED_PRECONDITION for another format version.
  static absl::StatusOr<ModelBundle> Load(const std::string& path);

  const BundleInfo& info() const { return info_; }
  // The format version of the file it was loaded from (when built: the version Save writes, 6
  // for the stacked set, 5 for the others).
  std::uint32_t format_version() const { return format_version_; }
  int robots() const { return static_cast<int>(bases_.size()); }
  const std::vector<Vec2>& bases() const { return bases_; }
  // Positioner and hole ids (sdss-v-apo bundles of format 3) and fiducials.
  const LayoutNames& names() const { return names_; }
  // The robot id of an SDSS-V positioner id; -1 when the bundle has no such positioner.
  int RobotOfPositioner(int positioner_id) const;
  // The layout as a focal plane: bases, hole and positioner ids, fiducials.
  absl::StatusOr<FocalPlane> Layout() const;
  const RobotModel& model(int robot) const { return models_[static_cast<size_t>(robot)]; }
  int stored_runs() const { return static_cast<int>(run_source_.size()); }
  // Support-vector runs: their index in the training dataset, and their targets and parities.
  int run_source(int run) const { return run_source_[static_cast<size_t>(run)]; }
  Vec2 run_target(int run, int robot) const { return run_targets_[Index(run, robot)]; }
  Parity run_parity(int run, int robot) const {
    return static_cast<Parity>(run_parity_[Index(run, robot)]);
  }
  long support_vectors() const;
  // FNV-1a of the file's content: names the bundle in logs and responses.
  const std::string& checksum() const { return checksum_; }

  const FeatureBuilder& features() const { return *features_; }
  // Scaled features of robot's support vectors (row-major).
  std::vector<double> SupportVectorFeatures(int robot) const;
  // The reference decision value for one assignment (targets and parities by robot id):
  // exact and slow (it rebuilds the support vectors' features).
  double Decision(int robot, const Vec2* targets, const Parity* parity) const;

 private:
  size_t Index(int run, int robot) const {
    return static_cast<size_t>(run) * bases_.size() + static_cast<size_t>(robot);
  }

  BundleInfo info_;
  std::uint32_t format_version_ = kBundleFormatVersion;
  std::vector<Vec2> bases_;
  LayoutNames names_;
  std::unordered_map<int, int> robot_of_positioner_;
  std::vector<std::int32_t> run_source_;
  std::vector<Vec2> run_targets_;
  std::vector<std::uint8_t> run_parity_;
  std::vector<RobotModel> models_;  // svm.sv_rows index run_source_
  std::string checksum_;
  std::shared_ptr<const FeatureBuilder> features_;

  // Builds features_ from the bases and checks it agrees with every model's neighbourhood.
  absl::Status InitFeatures();
  // Checks names_ against the robots and indexes the positioner ids.
  absl::Status InitNames();
};

// A part of a bundle, trained on one node of a cluster (`astroconv train --shard K/N`,
// deploy/slurm): the models of robots [first_robot, first_robot + models.size()), their support
// vectors as run indices of the training dataset. `astroconv bundle merge` assembles the parts
// into the bundle one `train` would have made (the same models, the same decision values).
// File: "ACMODELS", u32 version 4 for the stacked set, else 3 (1: before the distillation
// fields; 2: before the ridge's; 3: before the stacked MLP), the BundleInfo fields as in
// a bundle, u32 robots, u32 first_robot, u32 model count, u32 dataset runs, the models as in a
// bundle, FNV-1a trailer.
struct ModelShard {
  BundleInfo info;
  int robots = 0;  // of the layout
  int first_robot = 0;
  int dataset_runs = 0;  // runs of the training dataset (support vectors index them)
  std::vector<RobotModel> models;
};
absl::Status SaveModelShard(const ModelShard& shard, const std::string& path);
// Errors: NOT_FOUND; DATA_LOSS naming what is wrong (checksum first).
absl::StatusOr<ModelShard> LoadModelShard(const std::string& path);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_MODEL_MODEL_BUNDLE_H_
