#include "core/learn/trainer.h"

#include <algorithm>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "core/learn/rbf_ridge.h"
#include "core/learn/svm_training.h"

namespace astroconv {

std::vector<double> RobotRows(const Dataset& data, const FeatureBuilder& features, int robot,
                              const std::vector<int>& runs) {
  const size_t d = static_cast<size_t>(features.Dimension(robot));
  std::vector<double> rows(runs.size() * d);
  // Only the targets the features read are needed: gather them per run.
  const auto& hood = features.Reads(robot);
  std::vector<Vec2> targets(static_cast<size_t>(data.robots()));
  std::vector<Parity> parity(static_cast<size_t>(data.robots()));
  for (size_t r = 0; r < runs.size(); ++r) {
    for (int id : hood) {
      targets[static_cast<size_t>(id)] = data.target(runs[r], id);
      parity[static_cast<size_t>(id)] = data.parity(runs[r], id);
    }
    features.Raw(robot, targets.data(), parity.data(), &rows[r * d]);
  }
  return rows;
}

std::vector<std::uint8_t> RobotLabels(const Dataset& data, int robot,
                                      const std::vector<int>& runs) {
  std::vector<std::uint8_t> labels(runs.size());
  for (size_t r = 0; r < runs.size(); ++r) labels[r] = data.converged(runs[r], robot) ? 1 : 0;
  return labels;
}

namespace {

// A model's header and its scaled training rows (the scaling fitted on them).
RobotModel ModelFrame(const Dataset& data, const FeatureBuilder& features, int robot,
                      const Hyper& hyper, const std::vector<int>& train_runs,
                      std::vector<double>& rows) {
  RobotModel m;
  m.robot = robot;
  m.neighbourhood = features.Neighbourhood(robot);
  m.neighbourhood_type = static_cast<int>(m.neighbourhood.size()) - 1;
  m.hyper = hyper;
  const size_t d = static_cast<size_t>(features.Dimension(robot));
  rows = RobotRows(data, features, robot, train_runs);
  m.scaling = features.FitScaling(robot, rows);
  for (size_t r = 0; r < train_runs.size(); ++r) features.Scale(robot, m.scaling, &rows[r * d]);
  return m;
}

// Takes the fitted SVM (its rows turned into runs) and fits the sigmoid on the calibration runs.
absl::StatusOr<RobotModel> FinishModel(RobotModel m, absl::StatusOr<RbfSvm> svm,
                                       const Dataset& data, const FeatureBuilder& features,
                                       const std::vector<int>& train_runs,
                                       const std::vector<int>& calibration_runs) {
  if (!svm.ok())
    return absl::Status(svm.status().code(),
                        absl::StrFormat("robot %d: %s", m.robot, svm.status().message()));
  m.svm = *std::move(svm);
  for (int& row : m.svm.sv_rows) row = train_runs[static_cast<size_t>(row)];  // rows -> runs
  if (!calibration_runs.empty()) {
    const std::vector<double> sv = SupportVectorFeatures(m, data, features);
    m.platt = FitPlatt(Decisions(m, sv, features, data, calibration_runs),
                       RobotLabels(data, m.robot, calibration_runs));
  }
  return m;
}

}  // namespace

absl::StatusOr<RobotModel> TrainRobot(const Dataset& data, const FeatureBuilder& features,
                                      int robot, const Hyper& hyper,
                                      const std::vector<int>& train_runs,
                                      const std::vector<int>& calibration_runs) {
  if (train_runs.empty()) return absl::InvalidArgumentError("no training runs");
  std::vector<double> rows;
  RobotModel m = ModelFrame(data, features, robot, hyper, train_runs, rows);
  SvmParams params;
  params.omega1 = hyper.omega1;
  params.sigma = hyper.sigma;
  auto svm =
      TrainRbfSvm(rows, features.Dimension(robot), RobotLabels(data, robot, train_runs), params);
  return FinishModel(std::move(m), std::move(svm), data, features, train_runs, calibration_runs);
}

absl::StatusOr<RobotModel> DistillRobot(const Dataset& data, const FeatureBuilder& features,
                                        int robot, const Hyper& hyper,
                                        const std::vector<int>& train_runs,
                                        const std::vector<double>& teacher,
                                        const DistillParams& distill,
                                        const std::vector<int>& calibration_runs) {
  if (train_runs.empty()) return absl::InvalidArgumentError("no training runs");
  if (teacher.size() != train_runs.size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("robot %d: %d teacher values for %d training runs", robot, teacher.size(),
                        train_runs.size()));
  }
  std::vector<double> rows;
  RobotModel m = ModelFrame(data, features, robot, hyper, train_runs, rows);
  SvmParams params;
  params.sigma = hyper.sigma;
  params.c = distill.c;
  auto svm = TrainRbfSvr(rows, features.Dimension(robot), teacher, params, distill.epsilon);
  return FinishModel(std::move(m), std::move(svm), data, features, train_runs, calibration_runs);
}

absl::StatusOr<RobotModel> RidgeDistillRobot(
    const Dataset& data, const FeatureBuilder& features, int robot, const Hyper& hyper,
    const std::vector<int>& train_runs, const Dataset& fit_data, const std::vector<int>& fit_runs,
    const std::vector<double>& fit_teacher, const RidgeDistillParams& ridge,
    const std::vector<int>& calibration_runs) {
  if (train_runs.empty()) return absl::InvalidArgumentError("no training runs");
  if (fit_runs.empty()) return absl::InvalidArgumentError("no fit runs");
  if (fit_teacher.size() != fit_runs.size()) {
    return absl::InvalidArgumentError(absl::StrFormat("robot %d: %d teacher values for %d fit runs",
                                                      robot, fit_teacher.size(), fit_runs.size()));
  }
  if (!(ridge.clip > 0.0)) return absl::InvalidArgumentError("the teacher clip must be > 0");
  std::vector<double> centres;
  RobotModel m = ModelFrame(data, features, robot, hyper, train_runs, centres);
  const size_t d = static_cast<size_t>(features.Dimension(robot));
  std::vector<double> rows = RobotRows(fit_data, features, robot, fit_runs);
  for (size_t r = 0; r < fit_runs.size(); ++r) features.Scale(robot, m.scaling, &rows[r * d]);
  std::vector<double> y(fit_teacher.size());
  for (size_t k = 0; k < y.size(); ++k) y[k] = std::clamp(fit_teacher[k], -ridge.clip, ridge.clip);
  RbfRidgeParams params;
  params.gamma = 1.0 / (2.0 * hyper.sigma * hyper.sigma);
  params.lambda = ridge.lambda;
  auto svm = FitRbfRidge(centres, rows, y, static_cast<int>(d), params);
  return FinishModel(std::move(m), std::move(svm), data, features, train_runs, calibration_runs);
}

std::vector<double> SupportVectorFeatures(const RobotModel& model, const Dataset& training_data,
                                          const FeatureBuilder& features) {
  std::vector<double> sv = RobotRows(training_data, features, model.robot, model.svm.sv_rows);
  const size_t d = static_cast<size_t>(model.svm.dimension);
  for (size_t k = 0; k < model.svm.sv_rows.size(); ++k)
    features.Scale(model.robot, model.scaling, &sv[k * d]);
  return sv;
}

std::vector<double> Decisions(const RobotModel& model, const std::vector<double>& sv_features,
                              const FeatureBuilder& features, const Dataset& query,
                              const std::vector<int>& runs) {
  std::vector<double> rows = RobotRows(query, features, model.robot, runs);
  const size_t d = static_cast<size_t>(features.Dimension(model.robot));
  std::vector<double> out(runs.size());
  for (size_t r = 0; r < runs.size(); ++r) {
    features.Scale(model.robot, model.scaling, &rows[r * d]);
    out[r] = DecisionValue(model.svm, sv_features.data(), &rows[r * d]);
  }
  return out;
}

}  // namespace astroconv
