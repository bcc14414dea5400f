// How a bundle's predictions, computed exactly as the server computes them (the serving
// evaluator), agree with simulated outcomes on held-out runs (issue 14): the swarm rate's
// Pearson r and r², its MAE against a constant, the spreads, the selection gains of groups of
// runs, and per-robot balanced accuracy over every robot of the layout (so its mean is the
// population-weighted figure).
#ifndef ASTROCONV_CORE_LEARN_BUNDLE_SCORE_H_
#define ASTROCONV_CORE_LEARN_BUNDLE_SCORE_H_

#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/eval/fast_evaluator.h"
#include "core/learn/metrics.h"

namespace astroconv {

struct BundleScore {
  int runs = 0;
  // Per held-out run: the simulated converged fraction and the predicted rate (the mean
  // calibrated probability). The constant predictor is the held-out runs' own mean rate: the
  // best-placed constant, stricter than the training runs' mean.
  std::vector<double> simulated, predicted;
  SwarmRateAgreement rate;
  // Means over the layout's robots of each robot's held-out metrics (decision > 0 against
  // converged; AUC of the decision values). Robots whose held-out runs have one class only
  // count where the figure is defined.
  Metrics robots;
  // Per held-out run and robot (run-major, robots() a run): the decision value and the
  // simulated outcome, for analyses of the served predictions.
  std::vector<double> decisions;
  std::vector<std::uint8_t> converged;
};

// Whether `data` was simulated on the bundle's layout and scenario. Errors: INVALID_ARGUMENT
// when it has another robot count, other bases (1e-9 mm) or another scenario, naming `what`
// ("the held-out runs").
absl::Status CheckSameLayout(const ModelBundle& bundle, const Dataset& data, std::string_view what);
// The same for any model of `bases` and `scenario`, named `model` ("the pooled teacher") with
// its layout's name (empty: none recorded) in the messages.
absl::Status CheckSameLayout(const std::vector<Vec2>& bases, Scenario scenario,
                             std::string_view model, std::string_view model_layout,
                             const Dataset& data, std::string_view what);

// The served decision values of every robot in `runs` of `data` (run-major: robots() values a
// run), as the server computes them. Requires CheckSameLayout.
std::vector<double> BundleDecisions(const FastEvaluator& evaluator, const Dataset& data,
                                    const std::vector<int>& runs);

// Robot `robot`'s values out of run-major `values` (`robots` a run), in run order.
std::vector<double> RobotColumn(const std::vector<double>& values, int robots, int robot);

// Errors: INVALID_ARGUMENT when `heldout` has another robot count, other bases (1e-9 mm) or
// another scenario than the bundle, or no complete run.
absl::StatusOr<BundleScore> ScoreBundle(const FastEvaluator& evaluator, const Dataset& heldout,
                                        int group = 16);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_BUNDLE_SCORE_H_
