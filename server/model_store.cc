#include "server/model_store.h"

#include <chrono>
#include <cmath>
#include <optional>

#include "absl/strings/str_format.h"
#include "core/base/utc_time.h"
#include "core/plane/focal_plane.h"
#include "proto/parity.h"

namespace astroconv::server {

absl::StatusOr<std::shared_ptr<const ServedModel>> LoadServedModel(const std::string& path,
                                                                   int max_candidates,
                                                                   int query_threads,
                                                                   int max_field_targets) {
  const auto start = std::chrono::steady_clock::now();
  auto bundle = ModelBundle::Load(path);
  if (!bundle.ok()) return bundle.status();
  auto model = std::make_shared<ServedModel>();
  model->bundle = std::make_shared<const ModelBundle>(*std::move(bundle));
  auto evaluator = FastEvaluator::Create(
      model->bundle, {.threads = query_threads, .isa = std::nullopt, .prefetch = std::nullopt});
  if (!evaluator.ok()) return evaluator.status();
  model->evaluator = *std::move(evaluator);
  const ModelBundle& b = *model->bundle;
  model->rules.bases = b.bases();
  model->rules.scenario = b.info().scenario;
  model->rules.arms = b.features().options().arms;
  // A constrained bundle's runs all have the parity it was trained with.
  model->rules.constrained_parity = b.stored_runs() > 0 ? b.run_parity(0, 0) : Parity::kClockwise;
  model->rules.max_candidates = max_candidates;
  model->rules.max_field_targets = max_field_targets;
  const std::vector<std::int32_t>& positioners = b.names().positioner_ids;  // empty: unnamed
  for (size_t r = 0; r < positioners.size(); ++r)
    model->rules.robot_of_positioner.emplace(positioners[r], static_cast<int>(r));
  model->rules.collision_buffer_mm = b.features().options().collision.buffer_mm;
  // Format 3 bundles carry their layout's fiducials and names; older ones are rebuilt by name.
  auto plane = b.format_version() >= 3 ? b.Layout() : MakeLayout(b.info().layout, "");
  if (!plane.ok()) {
    model->plane_error = absl::StrFormat("layout '%s' cannot be rebuilt by the server (%s)",
                                         b.info().layout, plane.status().message());
  } else if (plane->robot_count() != b.robots()) {
    model->plane_error = absl::StrFormat("layout '%s' has %d robots; the bundle %d",
                                         b.info().layout, plane->robot_count(), b.robots());
  } else {
    bool same = true;
    for (int i = 0; i < b.robots(); ++i) {
      const Vec2 p = plane->robot(i).base, q = b.bases()[static_cast<size_t>(i)];
      same &= std::abs(p.x - q.x) < 1e-9 && std::abs(p.y - q.y) < 1e-9;
    }
    if (!same) {
      model->plane_error = absl::StrFormat(
          "layout '%s' rebuilt here has other bases than the bundle's", b.info().layout);
    } else {
      model->plane = std::make_unique<const FocalPlane>(*std::move(plane));
      model->geometry = std::make_unique<const PlanGeometry>(
          *model->plane, b.features().options().arms, b.features().options().collision);
    }
  }
  model->ref.set_bundle_id(b.checksum());
  model->ref.set_format_version(b.format_version());
  model->ref.set_path(path);
  model->loaded_utc = UtcTimestamp();
  model->load_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return std::shared_ptr<const ServedModel>(std::move(model));
}

v1::ModelInfo ModelInfoOf(const ServedModel& model) {
  const ModelBundle& b = *model.bundle;
  const BundleInfo& i = b.info();
  v1::ModelInfo info;
  *info.mutable_bundle() = model.ref;
  info.set_layout(i.layout);
  info.set_scenario(std::string(ScenarioName(i.scenario)));
  info.set_robots(b.robots());
  info.set_features(std::string(FeatureSetName(i.features.set)));
  for (const auto& [nt, h] : i.hyper.entries()) {
    v1::Hyperparameters* p = info.add_hyperparameters();
    p->set_neighbourhood_type(nt);
    p->set_omega1(h.omega1);
    p->set_sigma(h.sigma);
  }
  info.set_support_vectors(b.support_vectors());
  info.set_stored_runs(b.stored_runs());
  info.set_training_data(i.training_data);
  info.set_training_checksum(i.training_checksum);
  info.set_training_runs(i.training_runs);
  info.set_calibration_runs(i.calibration_runs);
  info.set_calibration(i.calibration);
  info.set_command(i.command);
  info.set_created_utc(i.created_utc);
  info.set_loaded_utc(model.loaded_utc);
  info.set_load_seconds(model.load_seconds);
  for (int r = 0; r < b.robots(); ++r) {
    v1::RobotBase* base = info.add_bases();
    base->set_robot_id(r);
    base->set_x_mm(b.bases()[static_cast<size_t>(r)].x);
    base->set_y_mm(b.bases()[static_cast<size_t>(r)].y);
    base->set_neighbourhood_type(static_cast<int>(b.model(r).neighbourhood.size()) - 1);
    if (b.names().named()) {
      base->set_positioner_id(b.names().positioner_ids[static_cast<size_t>(r)]);
      base->set_hole_id(b.names().hole_ids[static_cast<size_t>(r)]);
    }
  }
  for (const Fiducial& f : b.names().fiducials) {
    v1::FiducialPoint* p = info.add_fiducials();
    p->set_name(f.name);
    p->set_x_mm(f.position.x);
    p->set_y_mm(f.position.y);
  }
  info.set_collision_buffer_mm(model.rules.collision_buffer_mm);
  info.set_alpha_arm_mm(model.rules.arms.alpha_mm);
  info.set_beta_arm_mm(model.rules.arms.beta_mm);
  info.set_max_reach_mm(model.rules.arms.max_reach_mm());
  info.set_min_reach_mm(model.rules.arms.min_reach_mm());
  if (model.rules.scenario == Scenario::kConstrained) {
    info.set_constrained_parity(ToProtoParity(model.rules.constrained_parity));
  }
  return info;
}

}  // namespace astroconv::server
