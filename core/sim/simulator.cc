#include "core/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <functional>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "core/base/json_writer.h"

namespace astroconv {
namespace {

struct Move {
  int da;
  int db;
};
// "Stay" first, so that among equally good moves a robot prefers not to move.
constexpr Move kMoves[9] = {{0, 0},  {-1, -1}, {-1, 0}, {-1, 1}, {0, -1},
                            {0, 1},  {1, -1},  {1, 0},  {1, 1}};

int Sign(int v) { return (v > 0) - (v < 0); }

}  // namespace

std::string_view StopReasonName(StopReason r) {
  switch (r) {
    case StopReason::kAllConverged:
      return "all_converged";
    case StopReason::kDeadlock:
      return "deadlock";
    case StopReason::kTimeLimit:
      return "time_limit";
  }
  return "unknown";
}

int RunResult::converged_count() const {
  int n = 0;
  for (const auto& r : robots) n += r.converged ? 1 : 0;
  return n;
}

double RunResult::convergence_fraction() const {
  return robots.empty() ? 0.0 : static_cast<double>(converged_count()) / static_cast<double>(robots.size());
}

absl::StatusOr<Simulator> Simulator::Create(const FocalPlane& plane, const SimulatorParams& p) {
  auto bad = [](const char* what) { return absl::InvalidArgumentError(what); };
  if (!(p.arms.alpha_mm > 0.0) || !(p.arms.beta_mm > p.arms.alpha_mm)) {
    return bad("arm lengths must satisfy 0 < alpha < beta");
  }
  if (!(p.collision.buffer_mm > 0.0)) return bad("collision buffer must be > 0 mm");
  if (!(p.collision.fiducial_radius_mm >= 0.0)) return bad("fiducial radius must be >= 0 mm");
  if (p.steps_per_turn < 360 || p.steps_per_turn % 2 != 0) {
    return bad("steps per turn must be even and >= 360 (step <= 1 deg)");
  }
  if (!(p.dt_s > 0.0)) return bad("time step must be > 0 s");
  if (!(p.attraction_per_deg > 0.0)) return bad("attraction must be > 0");
  if (!(p.repulsion_gain >= 0.0)) return bad("repulsion gain must be >= 0");
  if (!(p.arrived_attraction_factor > 0.0) || p.arrived_attraction_factor > 1.0) {
    return bad("arrived attraction factor must be in (0, 1]");
  }
  if (!(p.repulsion_range_mm > 0.0)) return bad("repulsion range must be > 0 mm");
  if (p.deadlock_window_steps < 1) return bad("deadlock window must be >= 1 step");
  if (p.max_steps < 1) return bad("max steps must be >= 1");
  return Simulator(plane, p);
}

Simulator::PartnerTable::PartnerTable(const std::vector<std::vector<Partner>>& lists) {
  begin_.push_back(0);
  for (const auto& l : lists) {
    all_.insert(all_.end(), l.begin(), l.end());
    begin_.push_back(all_.size());
  }
}

Simulator::Simulator(const FocalPlane& plane, const SimulatorParams& params)
    : plane_(&plane), params_(params), grid_(params.steps_per_turn) {
  // Per robot: the robots close enough to collide with it, and the fiducials close enough to
  // touch it, each with the index of the pair.
  const size_t n = static_cast<size_t>(plane.robot_count());
  std::vector<std::vector<Partner>> robots(n), fiducials(n);
  for (auto [i, j] : plane.RobotPairsWithin(params_.collision.RobotPairRangeMm(params_.arms))) {
    robots[static_cast<size_t>(i)].push_back({j, robot_pairs_});
    robots[static_cast<size_t>(j)].push_back({i, robot_pairs_});
    ++robot_pairs_;
  }
  for (auto [i, f] : plane.FiducialPairsWithin(params_.collision.FiducialRangeMm(params_.arms))) {
    fiducials[static_cast<size_t>(i)].push_back({f, fiducial_pairs_});
    ++fiducial_pairs_;
  }
  robot_partners_ = PartnerTable(robots);
  fiducial_partners_ = PartnerTable(fiducials);

  const int n_steps = params_.steps_per_turn;
  cos_.resize(static_cast<size_t>(n_steps));
  sin_.resize(static_cast<size_t>(n_steps));
  for (int k = 0; k < n_steps; ++k) {
    const double rad = 2.0 * std::numbers::pi * k / n_steps;
    cos_[static_cast<size_t>(k)] = std::cos(rad);
    sin_[static_cast<size_t>(k)] = std::sin(rad);
  }
  // One move turns alpha and beta by at most one step each: the alpha tip moves by at most
  // l1 * step, the fibre by at most l1 * step + l2 * 2 * step (the beta arm's direction turns by
  // up to two steps), and every point of the beta segment in between.
  const double step_rad = 2.0 * std::numbers::pi / n_steps;
  max_step_motion_mm_ = (params_.arms.alpha_mm + 2.0 * params_.arms.beta_mm) * step_rad;
}

std::string Simulator::ParamsJson() const {
  const auto& p = params_;
  JsonWriter w;
  w.BeginObject()
      .Key("alpha_len_mm").Double(p.arms.alpha_mm)
      .Key("beta_len_mm").Double(p.arms.beta_mm)
      .Key("collision_buffer_mm").Double(p.collision.buffer_mm)
      .Key("fiducial_radius_mm").Double(p.collision.fiducial_radius_mm)
      .Key("step_deg").Double(p.step_deg())
      .Key("dt_s").Double(p.dt_s)
      .Key("attraction_per_deg").Double(p.attraction_per_deg)
      .Key("repulsion_gain").Double(p.repulsion_gain)
      .Key("repulsion_range_mm").Double(p.repulsion_range_mm)
      .Key("arrived_attraction_factor").Double(p.arrived_attraction_factor)
      .Key("deadlock_window_steps").Int(p.deadlock_window_steps)
      .Key("max_steps").Int(p.max_steps)
      .EndObject();
  return w.str();
}

absl::StatusOr<RunResult> Simulator::Run(const Assignment& assignment,
                                         const TrajectoryObserver& observer) const {
  const FocalPlane& plane = *plane_;
  const int n = plane.robot_count();
  const size_t nz = static_cast<size_t>(n);
  if (assignment.targets.size() != nz || assignment.parity.size() != nz) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "assignment has %d targets and %d parities, the layout has %d robots",
        assignment.targets.size(), assignment.parity.size(), n));
  }
  const int turn = grid_.steps_per_turn();
  const double step_deg = grid_.step_deg();
  const double l1 = params_.arms.alpha_mm;
  const double l2 = params_.arms.beta_mm;
  const double range = params_.repulsion_range_mm;
  const double gain = params_.repulsion_gain;
  const double att_per_step = params_.attraction_per_deg * step_deg;
  const double arrived_factor = params_.arrived_attraction_factor;
  const double two_buffer = 2.0 * params_.collision.buffer_mm;
  const double fid_contact = params_.collision.buffer_mm + params_.collision.fiducial_radius_mm;
  const double vmax = max_step_motion_mm_;
  const double beta_sq = l2 * l2;
  const double inv_beta_sq = 1.0 / beta_sq;

  // Per-robot state, in grid steps.
  std::vector<int> a(nz, 0), b(nz, turn / 2), ta(nz), tb(nz), bmin(nz), bmax(nz);
  std::vector<Pose> target_pose(nz);
  std::vector<int> dist(nz), best(nz), last_improve(nz, 0), arrival(nz, -1);
  std::vector<Segment> seg(nz);
  std::vector<Vec2> base(nz);
  for (size_t i = 0; i < nz; ++i) {
    base[i] = plane.robots()[i].base;
    auto pose = InverseKinematics(params_.arms, base[i], assignment.targets[i], assignment.parity[i]);
    if (!pose.ok()) {
      return absl::InvalidArgumentError(absl::StrFormat("robot %d: %s", i, pose.status().message()));
    }
    target_pose[i] = *pose;
    const GridPose g = grid_.Round(*pose);
    ta[i] = g.alpha;
    bmin[i] = grid_.BetaMin(assignment.parity[i]);
    bmax[i] = grid_.BetaMax(assignment.parity[i]);
    tb[i] = std::clamp(g.beta, bmin[i], bmax[i]);
  }
  auto distance = [&](size_t i, int aa, int bb) {
    return grid_.AlphaDistance(aa, ta[i]) + std::abs(bb - tb[i]);
  };
  auto segment = [&](size_t i, int aa, int bb) {
    const size_t ia = static_cast<size_t>(aa);
    int ab = aa + bb;  // < 2 * turn
    if (ab >= turn) ab -= turn;
    const size_t iab = static_cast<size_t>(ab);
    const Vec2 joint{base[i].x + l1 * cos_[ia], base[i].y + l1 * sin_[ia]};
    return Segment{joint, {joint.x + l2 * cos_[iab], joint.y + l2 * sin_[iab]}};
  };
  auto within_tolerance = [&](size_t i) {
    // Cheap test on the rounded target first; the exact one only near the target.
    if (grid_.AlphaDistance(a[i], ta[i]) > 1 || std::abs(b[i] - tb[i]) > 1) return false;
    double da = std::fmod(std::abs(a[i] * step_deg - target_pose[i].alpha_deg), 360.0);
    da = std::min(da, 360.0 - da);
    const double db = std::abs(b[i] * step_deg - target_pose[i].beta_deg);
    return da <= step_deg * (1.0 + 1e-9) && db <= step_deg * (1.0 + 1e-9);
  };

  int on_target = 0;
  std::vector<char> in_tolerance(nz, 0);
  for (size_t i = 0; i < nz; ++i) {
    in_tolerance[i] = within_tolerance(i);
    if (in_tolerance[i]) arrival[i] = 0;
    seg[i] = segment(i, a[i], b[i]);
    dist[i] = best[i] = distance(i, a[i], b[i]);
    if (dist[i] == 0) ++on_target;
  }
  std::vector<int> robot_wake(static_cast<size_t>(robot_pairs_), 0);
  std::vector<int> fiducial_wake(static_cast<size_t>(fiducial_pairs_), 0);
  std::vector<int> min_wake(nz, 0);  // a lower bound of the robot's pair wakes
  const auto& fiducials = plane.fiducials();

  RunResult result;
  auto count_collisions = [&]() {
    int c = 0;
    for (size_t i = 0; i < nz; ++i) {
      for (const Partner& p : robot_partners_[i]) {
        if (static_cast<size_t>(p.other) > i &&
            std::sqrt(SegmentDistanceSqSameLength(seg[i], seg[static_cast<size_t>(p.other)], beta_sq, inv_beta_sq)) < two_buffer) {
          ++c;
        }
      }
      for (const Partner& p : fiducial_partners_[i]) {
        if (PointSegmentDistanceSq(fiducials[static_cast<size_t>(p.other)].position, seg[i]) <
            fid_contact * fid_contact) {
          ++c;
        }
      }
    }
    return c;
  };
  std::vector<GridPose> poses;
  auto observe = [&](int step) {
    if (!observer) return;
    poses.resize(nz);
    for (size_t i = 0; i < nz; ++i) poses[i] = {a[i], b[i]};
    observer(step, poses);
  };
  observe(0);

  // The step from which a pair whose clearance is `c` after a move at step t must be looked at
  // again. Before it neither robot can bring the pair within the repulsion range: each move
  // closes it by at most vmax, and by step s > t the other robot may have moved at step t and
  // both at steps t+1..s, i.e. 2(s - t) + 1 moves. A pair left "due" at t is also checked by the
  // other robot if that one has still to move in this step.
  auto wake_after = [&](int t, double c) {
    const double free_steps = (c - range - vmax) / (2.0 * vmax);
    if (!(free_steps > 0.0)) return t;
    return t + static_cast<int>(std::min(free_steps, 1e6));
  };

  // Priority: the robot farthest from its target chooses first; ties by id.
  auto priority_key = [&](size_t i) {
    return (static_cast<std::uint64_t>(0xFFFFFF - dist[i]) << 32) | i;
  };
  int last_progress = 0;
  std::vector<std::uint32_t> order(nz);
  for (size_t i = 0; i < nz; ++i) order[i] = static_cast<std::uint32_t>(i);
  std::vector<char> queued(nz, 0);
  int t = 0;
  result.stop_reason = StopReason::kTimeLimit;

  // A robot that chose to stay sleeps until a robot near it moves or a new pair of it falls
  // due: until then it would choose to stay again, so it need not be looked at. (Typical of
  // blocked robots; the outcome is the same with or without this shortcut.)
  std::vector<char> sleeping(nz, 0);
  std::vector<int> sleep_until(nz, 0);
  std::vector<double> clear_now, clear_best;
  struct DuePair {
    int other;
    int pair;
    bool fiducial;
    double clearance;  // at the robot's current pose
  };
  std::vector<DuePair> due;
  std::vector<int> relevant;

  auto apply = [&](size_t i, int na, int nb, const Segment& s, int step) {
    ++result.moves;
    const int old = dist[i];
    a[i] = na;
    b[i] = nb;
    seg[i] = s;
    dist[i] = distance(i, na, nb);
    if (dist[i] < best[i]) {
      best[i] = dist[i];
      last_improve[i] = step + 1;
      last_progress = step + 1;
    }
    if (old != 0 && dist[i] == 0) ++on_target;
    if (old == 0 && dist[i] != 0) --on_target;
    const bool now = within_tolerance(i);
    if (now && !in_tolerance[i]) arrival[i] = step + 1;
    in_tolerance[i] = now;
  };
  // The move with the least attraction: one step toward the target on each joint. When the
  // target is exactly opposite in alpha both ways are equal, and -1 wins, as in kMoves order.
  auto GreedyTarget = [&](size_t i) {
    int diff = ta[i] - a[i];
    if (diff < 0) diff += turn;
    const int da = diff == 0 ? 0 : (diff < turn / 2 ? 1 : -1);
    int na = a[i] + da;
    if (na < 0) na += turn;
    if (na >= turn) na -= turn;
    return GridPose{na, b[i] + Sign(tb[i] - b[i])};
  };
  auto greedy_move = [&](size_t i, int step) {
    if (dist[i] == 0) return;
    const GridPose g = GreedyTarget(i);
    apply(i, g.alpha, g.beta, segment(i, g.alpha, g.beta), step);
  };

  for (t = 0; t < params_.max_steps; ++t) {
    // Priority order for this step: keys change by at most two steps a robot per step, so an
    // insertion sort of last step's order costs about one pass.
    for (size_t k = 1; k < nz; ++k) {
      const std::uint32_t r = order[k];
      const std::uint64_t rk = priority_key(r);
      size_t q = k;
      while (q > 0 && priority_key(order[q - 1]) > rk) {
        order[q] = order[q - 1];
        --q;
      }
      order[q] = r;
    }
    for (size_t i = 0; i < nz; ++i) {
      queued[i] = 0;
      if (sleeping[i]) {
        if (t < sleep_until[i]) continue;  // queued below if a neighbour moves before its turn
        sleeping[i] = 0;
      }
      if (min_wake[i] <= t) {
        int m = std::numeric_limits<int>::max();
        for (const Partner& p : robot_partners_[i]) m = std::min(m, robot_wake[static_cast<size_t>(p.pair)]);
        for (const Partner& p : fiducial_partners_[i]) m = std::min(m, fiducial_wake[static_cast<size_t>(p.pair)]);
        min_wake[i] = m;
      }
      if (min_wake[i] <= t) {
        queued[i] = 1;
      } else {
        greedy_move(i, t);  // nothing within reach of it this step: straight to the target
      }
    }
    // Robots with a pair due decide in priority order; a sleeping robot woken by a move joins
    // if its turn has not passed yet.
    for (size_t pos = 0; pos < nz; ++pos) {
      const size_t i = order[pos];
      if (!queued[i]) continue;
      const std::uint64_t key = priority_key(i);
      if (sleeping[i]) {
        if (t < sleep_until[i]) continue;
        sleeping[i] = 0;
      }
      // The due pairs, with their clearance at the current pose. A partner farther than the
      // repulsion range plus one move cannot matter to any candidate move: only the others
      // ("relevant") are checked for each candidate.
      due.clear();
      relevant.clear();
      for (const Partner& p : robot_partners_[i]) {
        if (robot_wake[static_cast<size_t>(p.pair)] > t) continue;
        ++result.distance_checks;
        const double c = std::sqrt(SegmentDistanceSqSameLength(seg[i], seg[static_cast<size_t>(p.other)], beta_sq, inv_beta_sq)) - two_buffer;
        if (c - vmax <= range) relevant.push_back(static_cast<int>(due.size()));
        due.push_back({p.other, p.pair, false, c});
      }
      for (const Partner& p : fiducial_partners_[i]) {
        if (fiducial_wake[static_cast<size_t>(p.pair)] > t) continue;
        ++result.distance_checks;
        const double c =
            std::sqrt(PointSegmentDistanceSq(fiducials[static_cast<size_t>(p.other)].position, seg[i])) -
            fid_contact;
        if (c - vmax <= range) relevant.push_back(static_cast<int>(due.size()));
        due.push_back({p.other, p.pair, true, c});
      }
      if (due.empty()) {
        greedy_move(i, t);
        continue;
      }
      int best_a = a[i], best_b = b[i];
      Segment best_seg = seg[i];
      const size_t n_rel = relevant.size();
      clear_best.resize(n_rel);
      if (n_rel == 0) {
        if (dist[i] != 0) {
          const GridPose g = GreedyTarget(i);
          best_a = g.alpha;
          best_b = g.beta;
          best_seg = segment(i, best_a, best_b);
        }
      } else {
        // Candidates in order of attraction, ties in kMoves order (stay first): bucketed by
        // steps left, which differ by at most 2 from the current distance.
        int alpha_to[3], alpha_left[3], beta_left[3];
        for (int d = -1; d <= 1; ++d) {
          int na = a[i] + d;
          if (na < 0) na += turn;
          if (na >= turn) na -= turn;
          alpha_to[d + 1] = na;
          alpha_left[d + 1] = grid_.AlphaDistance(na, ta[i]);
          beta_left[d + 1] = std::abs(b[i] + d - tb[i]);
        }
        int bucket_size[5] = {0, 0, 0, 0, 0};
        int bucket[5][9];
        const int base_left = dist[i] - 2;
        for (int k = 0; k < 9; ++k) {
          const int nb = b[i] + kMoves[k].db;
          if (nb < bmin[i] || nb > bmax[i]) continue;
          const int left = alpha_left[kMoves[k].da + 1] + beta_left[kMoves[k].db + 1];
          const int q = left - base_left;
          bucket[q][bucket_size[q]++] = k;
        }
        const double weight = (best[i] == 0 ? arrived_factor : 1.0) * att_per_step;
        clear_now.resize(n_rel);
        double best_u = std::numeric_limits<double>::infinity();
        int best_index = -1;
        bool done = false;
        for (int q = 0; q < 5 && !done; ++q) {
          const double att = weight * (base_left + q);
          for (int m = 0; m < bucket_size[q]; ++m) {
            const int k = bucket[q][m];
            if (att > best_u || (att == best_u && k > best_index)) {
              done = true;  // repulsion only adds: no later candidate can win
              break;
            }
            const int na = alpha_to[kMoves[k].da + 1];
            const int nb = b[i] + kMoves[k].db;
            const Segment s = k == 0 ? seg[i] : segment(i, na, nb);
            double u = att;
            bool ok = true;
            ++result.candidates;
            result.distance_checks += static_cast<long>(n_rel);
            for (size_t r = 0; r < n_rel; ++r) {
              const DuePair& dp = due[static_cast<size_t>(relevant[r])];
              double d2;
              double contact;
              if (!dp.fiducial) {
                d2 = SegmentDistanceSqSameLength(s, seg[static_cast<size_t>(dp.other)], beta_sq, inv_beta_sq);
                contact = two_buffer;
              } else {
                d2 = PointSegmentDistanceSq(fiducials[static_cast<size_t>(dp.other)].position, s);
                contact = fid_contact;
              }
              if (d2 <= contact * contact) {
                ok = false;
                break;
              }
              const double c = std::sqrt(d2) - contact;
              clear_now[r] = c;
              if (c < range) {
                const double x = range / c - 1.0;
                u += gain * x * x;
              }
            }
            if (ok && (u < best_u || (u == best_u && k < best_index))) {
              best_u = u;
              best_index = k;
              best_a = na;
              best_b = nb;
              best_seg = s;
              clear_best.swap(clear_now);
              clear_now.resize(n_rel);
            }
          }
        }
        if (best_index < 0) {
          // Cannot happen while the invariant holds (staying is always collision-free); stay,
          // and let the collision count report it.
          best_a = a[i];
          best_b = b[i];
          best_seg = seg[i];
          for (size_t r = 0; r < n_rel; ++r) clear_best[r] = due[static_cast<size_t>(relevant[r])].clearance;
        }
      }
      const bool stays = best_a == a[i] && best_b == b[i];
      if (!stays) apply(i, best_a, best_b, best_seg, t);
      // New wakes: exact clearances for the relevant pairs, a lower bound (one move closer)
      // for the others.
      for (size_t r = 0; r < n_rel; ++r) due[static_cast<size_t>(relevant[r])].clearance = clear_best[r];
      for (size_t k = 0, r = 0; k < due.size(); ++k) {
        DuePair& dp = due[k];
        if (r < n_rel && relevant[r] == static_cast<int>(k)) {
          ++r;
        } else if (!stays) {
          dp.clearance -= vmax;
        }
        const int w = wake_after(t, dp.clearance);
        if (dp.fiducial) {
          fiducial_wake[static_cast<size_t>(dp.pair)] = w;
          continue;
        }
        robot_wake[static_cast<size_t>(dp.pair)] = w;
        // The partner must look again when this pair next falls due, or now if this robot moved.
        const size_t other = static_cast<size_t>(dp.other);
        if (!stays && sleeping[other]) {
          sleeping[other] = 0;
          const std::uint64_t other_key = priority_key(other);
          if (other_key > key) queued[other] = 1;  // its turn is still to come
        }
        if (w > t) sleep_until[other] = std::min(sleep_until[other], w);
      }
      if (stays) {
        int next = std::numeric_limits<int>::max();
        for (const Partner& p : robot_partners_[i]) {
          const int w = robot_wake[static_cast<size_t>(p.pair)];
          if (w > t) next = std::min(next, w);
        }
        for (const Partner& p : fiducial_partners_[i]) {
          const int w = fiducial_wake[static_cast<size_t>(p.pair)];
          if (w > t) next = std::min(next, w);
        }
        sleeping[i] = 1;
        sleep_until[i] = next;
      }
    }
    if (params_.verify_every_step) result.collisions += count_collisions();
    observe(t + 1);
    if (on_target == n) {
      result.stop_reason = StopReason::kAllConverged;
      ++t;
      break;
    }
    if (t + 1 - last_progress >= params_.deadlock_window_steps) {
      result.stop_reason = StopReason::kDeadlock;
      ++t;
      break;
    }
  }
  result.steps = t;
  if (!params_.verify_every_step) result.collisions = count_collisions();

  result.robots.resize(nz);
  for (size_t i = 0; i < nz; ++i) {
    RobotOutcome& o = result.robots[i];
    o.final_pose = grid_.ToPose({a[i], b[i]});
    o.converged = within_tolerance(i);
    o.arrival_step = o.converged ? arrival[i] : -1;
    o.progressing_at_end = !o.converged && last_improve[i] > result.steps - params_.deadlock_window_steps;
  }
  return result;
}

}  // namespace astroconv
