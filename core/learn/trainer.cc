#include "core/learn/trainer.h"

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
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

absl::StatusOr<RobotModel> TrainRobot(const Dataset& data, const FeatureBuilder& features,
                                      int robot, const Hyper& hyper,
                                      const std::vector<int>& train_runs,
                                      const std::vector<int>& calibration_runs) {
  if (train_runs.empty()) return absl::InvalidArgumentError("no training runs");
  RobotModel m;
  m.robot = robot;
  m.neighbourhood = features.Neighbourhood(robot);
  m.neighbourhood_type = static_cast<int>(m.neighbourhood.size()) - 1;
  m.hyper = hyper;
  const int d = features.Dimension(robot);
  std::vector<double> rows = RobotRows(data, features, robot, train_runs);
  m.scaling = features.FitScaling(robot, rows);
  for (size_t r = 0; r < train_runs.size(); ++r)
    features.Scale(robot, m.scaling, &rows[r * static_cast<size_t>(d)]);
  SvmParams params;
  params.omega1 = hyper.omega1;
  params.sigma = hyper.sigma;
  auto svm = TrainRbfSvm(rows, d, RobotLabels(data, robot, train_runs), params);
  if (!svm.ok())
    return absl::Status(svm.status().code(),
                        absl::StrFormat("robot %d: %s", robot, svm.status().message()));
  m.svm = *std::move(svm);
  for (int& row : m.svm.sv_rows) row = train_runs[static_cast<size_t>(row)];  // rows -> runs
  if (!calibration_runs.empty()) {
    const std::vector<double> sv = SupportVectorFeatures(m, data, features);
    m.platt = FitPlatt(Decisions(m, sv, features, data, calibration_runs),
                       RobotLabels(data, robot, calibration_runs));
  }
  return m;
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
