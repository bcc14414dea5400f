#include "core/sim/simulator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "core/base/json_writer.h"
#include "core/base/status_macros.h"

namespace astroconv {
namespace {

struct Move {
  int da;
  int db;
};
// "Stay" first, so that among equally good moves a robot prefers not to move.
constexpr Move kMoves[9] = {{0, 0}, {-1, -1}, {-1, 0}, {-1, 1}, {0, -1},
                            {0, 1}, {1, -1},  {1, 0},  {1, 1}};

int Sign(int v) { return (v > 0) - (v < 0); }

// The nine moves in order of attraction (steps left to the target, then kMoves order), for each
// way the target can lie: in alpha at the robot's angle (either move adds a step), one way or
// the other, or exactly opposite (either move saves one); in beta at it, above or below. delta:
// the move's change of the steps left.
struct MoveOrder {
  int k[9];
  int delta[9];
};
constexpr int kAlphaAt = 0, kAlphaUp = 1, kAlphaDown = 2, kAlphaOpposite = 3;
constexpr int kBetaAt = 0, kBetaUp = 1, kBetaDown = 2;
constexpr std::array<MoveOrder, 12> MakeMoveOrders() {
  std::array<MoveOrder, 12> orders{};
  for (int as = 0; as < 4; ++as) {
    for (int bs = 0; bs < 3; ++bs) {
      int d[9] = {};
      for (int k = 0; k < 9; ++k) {
        const int da = kMoves[k].da, db = kMoves[k].db;
        if (da != 0) {
          d[k] += as == kAlphaAt         ? 1
                  : as == kAlphaOpposite ? -1
                                         : (da == (as == kAlphaUp ? 1 : -1) ? -1 : 1);
        }
        if (db != 0) d[k] += bs == kBetaAt ? 1 : (db == (bs == kBetaUp ? 1 : -1) ? -1 : 1);
      }
      MoveOrder& o = orders[static_cast<size_t>(as * 3 + bs)];
      int n = 0;
      for (int delta = -2; delta <= 2; ++delta) {
        for (int k = 0; k < 9; ++k) {
          if (d[k] != delta) continue;
          o.k[n] = k;
          o.delta[n] = delta;
          ++n;
        }
      }
    }
  }
  return orders;
}
constexpr std::array<MoveOrder, 12> kMoveOrders = MakeMoveOrders();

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
  return robots.empty()
             ? 0.0
             : static_cast<double>(converged_count()) / static_cast<double>(robots.size());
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
      .Key("alpha_len_mm")
      .Double(p.arms.alpha_mm)
      .Key("beta_len_mm")
      .Double(p.arms.beta_mm)
      .Key("collision_buffer_mm")
      .Double(p.collision.buffer_mm)
      .Key("fiducial_radius_mm")
      .Double(p.collision.fiducial_radius_mm)
      .Key("step_deg")
      .Double(p.step_deg())
      .Key("dt_s")
      .Double(p.dt_s)
      .Key("attraction_per_deg")
      .Double(p.attraction_per_deg)
      .Key("repulsion_gain")
      .Double(p.repulsion_gain)
      .Key("repulsion_range_mm")
      .Double(p.repulsion_range_mm)
      .Key("arrived_attraction_factor")
      .Double(p.arrived_attraction_factor)
      .Key("deadlock_window_steps")
      .Int(p.deadlock_window_steps)
      .Key("max_steps")
      .Int(p.max_steps)
      .EndObject();
  return w.str();
}

// One run: the robots' state and the planner's rules, applied step by step (docs/SIMULATOR.md).
// Every robot starts folded; a step lets each robot, in priority order, take the move of least
// potential that collides with nothing, and robots with nothing near go straight to their
// targets. A robot whose every pair is far away, or that chose to stay, is not looked at again
// until a pair could matter (the pair's "wake"), which gives the same outcome as looking.
class Simulator::Coordination {
 public:
  Coordination(const Simulator& sim, const Assignment& assignment,
               const TrajectoryObserver& observer);
  // The target poses on the grid. Error: INVALID_ARGUMENT naming a robot whose target is out of
  // its reach.
  absl::Status SetTargets();
  // Steps until every robot is on target, a deadlock, or the time limit.
  RunResult Run();

 private:
  // A pair of the robot deciding whose wake has come, with its clearance at the current pose.
  struct DuePair {
    int other;
    int pair;
    bool fiducial;
    double clearance;
    double d2;    // the squared distance it came from (the "stay" candidate reuses it)
    double u, v;  // robot pairs: the closest points' parameters on this arm and the other's
  };

  // Steps from (aa, bb) to robot i's target pose on the grid.
  int Distance(size_t i, int aa, int bb) const {
    return sim_.grid_.AlphaDistance(aa, ta_[i]) + std::abs(bb - tb_[i]);
  }
  // Robot i's beta arm at (aa, bb).
  Segment ArmSegment(size_t i, int aa, int bb) const {
    const size_t ia = static_cast<size_t>(aa);
    int ab = aa + bb;  // < 2 * turn
    if (ab >= turn_) ab -= turn_;
    const size_t iab = static_cast<size_t>(ab);
    const Vec2 joint{base_[i].x + l1_ * sim_.cos_[ia], base_[i].y + l1_ * sim_.sin_[ia]};
    return Segment{joint, {joint.x + l2_ * sim_.cos_[iab], joint.y + l2_ * sim_.sin_[iab]}};
  }
  // The squared distance of robot i's beta arm `si` to robot j's `sj`, computed with the lower
  // id's arm first, so that the same two poses give the same bits whichever robot measures them
  // (and a measurement can be kept for the partner); u and v: the closest points' parameters on
  // si and sj.
  double ArmDistanceSq(size_t i, const Segment& si, size_t j, const Segment& sj, double& u,
                       double& v) const {
    return i < j ? SegmentDistanceSqSameLength(si, sj, beta_sq_, inv_beta_sq_, u, v)
                 : SegmentDistanceSqSameLength(sj, si, beta_sq_, inv_beta_sq_, v, u);
  }
  // The squared distance of robot i's beta arm `s` to a due pair's partner (its beta arm, or the
  // fiducial); u and v as above (0 for a fiducial).
  double PartnerDistanceSq(size_t i, const Segment& s, const DuePair& dp, double& u,
                           double& v) const {
    if (dp.fiducial) {
      u = v = 0.0;
      return PointSegmentDistanceSq(fiducials_[static_cast<size_t>(dp.other)].position, s);
    }
    const size_t o = static_cast<size_t>(dp.other);
    return ArmDistanceSq(i, s, o, seg_[o], u, v);
  }
  double Contact(const DuePair& dp) const { return dp.fiducial ? fid_contact_ : two_buffer_; }
  // The repulsion of a pair at clearance c < range_ (SimulatorParams: gain (range / c - 1)^2).
  double Repulsion(double c) const {
    const double x = range_ / c - 1.0;
    return gain_ * x * x;
  }
  // Robot i within one step of its (unrounded) target pose on both joints: converged.
  bool WithinTolerance(size_t i) const;
  int CountCollisions() const;
  void Observe(int step);
  // How many more moves, of either robot, a pair whose clearance is `c` can take and stay
  // irrelevant: while fewer have been made, its clearance exceeds the repulsion range by more
  // than one move (each move closes it by at most vmax), so no candidate move of either robot
  // can feel it. The pair "may be near" once its robots' move counts reach the sum at the
  // measurement plus this.
  int MovesUntilNear(double c) const {
    if (params_.measure_everything) return 0;
    const double f = (c - range_ - kNearMarginMm) / vmax_;
    if (!(f > 1.0)) return 0;
    return static_cast<int>(std::min(std::ceil(f - 1.0), 1e8));
  }
  // Pairs are looked at by time and confirmed by moves. A robot pair is "due" from its wake on:
  // each robot of it looks at it at its turn, measures it if it may be near (its moves to go are
  // used up) and, if one move would make it near, wakes its partner when it moves. The wake is
  // set so that no move before it can use up the last move to go: each robot moves at most once
  // a step, so after a decision at step t (the other robot may still move at t) a pair with
  // `left` moves to go gets the wake t + left / 2, and one looked at by a robot at its turn in
  // step t (at most two moves of the pair remain in it) t + (left - 1) / 2, if left >= 3. So every
  // move that makes a pair near is made by a robot looking at it, which wakes its partner: a
  // robot at rest sleeps until a partner's move may matter to it, however long. A pair whose
  // robots rest (both on their targets) is put off by its looks and costs no decision. A
  // fiducial pair counts only its robot's moves, one a step, and wakes nobody: looked at with
  // `left` >= 1 to go, t + left; after a decision, t + left + 1 (its robot looks again at the
  // next step at the earliest), or t while it may be near.
  static int WakeAfterDecision(int t, int left) { return t + left / 2; }
  static int WakeAfterLook(int t, int left) { return t + (left - 1) / 2; }  // left >= 3
  static int FiducialWakeAfterDecision(int t, int left) { return left == 0 ? t : t + left + 1; }
  static int FiducialWakeAfterLook(int t, int left) { return t + left; }  // left >= 1
  int PairMoves(size_t i, const DuePair& dp) const {
    return dp.fiducial ? moves_[i] : moves_[i] + moves_[static_cast<size_t>(dp.other)];
  }
  // Priority: the robot farthest from its target chooses first; ties by id.
  std::uint64_t PriorityKey(size_t i) const {
    return (static_cast<std::uint64_t>(0xFFFFFF - dist_[i]) << 32) | i;
  }
  void MoveTo(size_t i, int na, int nb, const Segment& s, int step);
  // The move with the least attraction: one step toward the target on each joint. When the
  // target is exactly opposite in alpha both ways are equal, and -1 wins, as in kMoves order.
  GridPose StepTowardTarget(size_t i) const;
  // Steps from robot i's alpha up to its target's, in [0, turn).
  int AlphaStepsUp(size_t i) const {
    const int diff = ta_[i] - a_[i];
    return diff < 0 ? diff + turn_ : diff;
  }
  // Alpha `a` turned by da (one step at most), in [0, turn).
  int AlphaPlus(int a, int da) const {
    const int na = a + da;
    return na < 0 ? na + turn_ : na >= turn_ ? na - turn_ : na;
  }
  void MoveStraight(size_t i, int step) {
    if (dist_[i] == 0) return;
    const GridPose g = StepTowardTarget(i);
    MoveTo(i, g.alpha, g.beta, ArmSegment(i, g.alpha, g.beta), step);
  }

  // The rules of one step t, in order.
  void SortByPriority();
  void MoveInPriorityOrder(int t);
  // Robot i's decision at step t: its due pairs, its move, the pairs' new wakes, and sleep when
  // it stays.
  void Decide(size_t i, int t);
  // Looks at robot i's pairs whose wake has come: measures those whose budget is used up, into
  // relevant_ (within one move of the repulsion range) and others_; fills edge_ with those that
  // its move may make near, and puts off those that no move of this step can; min_wake_ gets
  // the least wake left. False when none is measured.
  bool CollectDuePairs(size_t i, int t);
  // Wakes the partners in edge_ (their pairs may be near after the deciding robot's move).
  void WakeEdgePartners();
  // Among the moves in order of attraction, the first of least potential that collides with
  // nothing; clear_best_ gets its clearances to the relevant pairs.
  void ChooseLeastPotentialMove(size_t i, int& best_a, int& best_b, Segment& best_seg);
  // The same, compiled apart for the commonest case of one relevant pair (kOne).
  template <bool kOne>
  void ChooseAmongCandidates(size_t i, int& best_a, int& best_b, Segment& best_seg);
  void UpdateWakes(size_t i, bool stays, int t);
  // One due pair's new budget and wake, from its clearance (exact, or a lower bound).
  void SetWakes(size_t i, const DuePair& dp, bool stays, int t);
  RunResult Finish(int steps);

  const Simulator& sim_;
  const Assignment& assignment_;
  const TrajectoryObserver& observer_;
  const SimulatorParams& params_;
  const std::vector<Fiducial>& fiducials_;
  const size_t nz_;
  const int turn_;
  const double step_deg_, l1_, l2_, range_, gain_, att_per_step_, arrived_factor_, two_buffer_,
      fid_contact_, vmax_, beta_sq_, inv_beta_sq_;
  // A margin on the pairs' move budgets, far above the distances' rounding.
  static constexpr double kNearMarginMm = 1e-7;
  // The margin of the candidates' bounds, far above the distances' rounding too.
  static constexpr double kMarginMm = 1e-7;
  // The most one alpha step, and one beta step, moves any point of a beta arm (vmax_ is both).
  const double alpha_motion_, beta_motion_;
  // Per move of kMoves, the most it moves any point of the beta arm, plus kMarginMm.
  std::array<double, 9> motion_;

  // Per-robot state, in grid steps.
  std::vector<int> a_, b_, ta_, tb_, bmin_, bmax_;
  std::vector<Pose> target_pose_;
  std::vector<int> dist_, best_, last_improve_, arrival_;
  std::vector<Segment> seg_;
  std::vector<Vec2> base_;
  std::vector<char> in_tolerance_;
  int on_target_ = 0;
  std::vector<int> robot_wake_, fiducial_wake_;
  // Per robot, the moves it made; per pair, the move count (of both robots, or of the robot for
  // a fiducial) from which it may be near.
  std::vector<int> moves_, robot_near_at_, fiducial_near_at_;
  // Partners of pairs that were not near at the deciding robot's turn but would be after one
  // more move: woken if the robot moves.
  std::vector<int> edge_;
  std::vector<int> min_wake_;  // a lower bound of the robot's pair wakes
  int last_progress_ = 0;
  std::vector<std::uint32_t> order_;
  // A robot that chose to stay (or is on its target with nothing near) sleeps until a partner's
  // move may matter to it: until then it would choose to stay again, so it need not be looked
  // at. (Typical of blocked and arrived robots; the outcome is the same without this shortcut.)
  std::vector<char> sleeping_;
  const char shortcuts_;  // 0 with measure_everything: no robot sleeps, nothing is kept
  // A relevant pair's measurement for one candidate: clearance (NaN: not measured), squared
  // distance and closest points.
  struct Measured {
    double c, d2, u, v;
  };
  std::vector<Measured> clear_now_, clear_best_;
  // Per robot pair, its last measurement and the two robots' move counts then (lower id
  // first): while neither has moved since, it is the pair's distance now.
  struct ArmMeasure {
    int moves_lo = -1, moves_hi = -1;
    double d2 = 0.0, u_lo = 0.0, u_hi = 0.0;
  };
  std::vector<ArmMeasure> measured_;
  // Keeps robot i's measurement of its pair with `other` at their current poses (u on i's arm).
  void KeepMeasure(size_t i, int other, int pair, double d2, double u, double v);
  // The kept measurement, seen from robot i, if neither robot has moved since it was made.
  bool FindKept(size_t i, int other, int pair, double& d2, double& u, double& v) const {
    const size_t o = static_cast<size_t>(other);
    const ArmMeasure& am = measured_[static_cast<size_t>(pair)];
    if (am.moves_lo != moves_[std::min(i, o)] || am.moves_hi != moves_[std::max(i, o)] ||
        !shortcuts_) {
      return false;
    }
    d2 = am.d2;
    u = i < o ? am.u_lo : am.u_hi;
    v = i < o ? am.u_hi : am.u_lo;
    return true;
  }
  // The due pairs measured at the deciding robot's turn: those within one move of the repulsion
  // range ("relevant", in the partners' order, which the potentials' sums follow) and the others.
  std::vector<DuePair> relevant_, others_;
  std::vector<GridPose> poses_;
  RunResult result_;
};

Simulator::Coordination::Coordination(const Simulator& sim, const Assignment& assignment,
                                      const TrajectoryObserver& observer)
    : sim_(sim),
      assignment_(assignment),
      observer_(observer),
      params_(sim.params_),
      fiducials_(sim.plane_->fiducials()),
      nz_(static_cast<size_t>(sim.plane_->robot_count())),
      turn_(sim.grid_.steps_per_turn()),
      step_deg_(sim.grid_.step_deg()),
      l1_(params_.arms.alpha_mm),
      l2_(params_.arms.beta_mm),
      range_(params_.repulsion_range_mm),
      gain_(params_.repulsion_gain),
      att_per_step_(params_.attraction_per_deg * step_deg_),
      arrived_factor_(params_.arrived_attraction_factor),
      two_buffer_(2.0 * params_.collision.buffer_mm),
      fid_contact_(params_.collision.buffer_mm + params_.collision.fiducial_radius_mm),
      vmax_(sim.max_step_motion_mm_),
      beta_sq_(l2_ * l2_),
      inv_beta_sq_(1.0 / beta_sq_),
      alpha_motion_((l1_ + l2_) * (step_deg_ * std::numbers::pi / 180.0)),
      beta_motion_(l2_ * (step_deg_ * std::numbers::pi / 180.0)),
      a_(nz_, 0),
      b_(nz_, turn_ / 2),
      ta_(nz_),
      tb_(nz_),
      bmin_(nz_),
      bmax_(nz_),
      target_pose_(nz_),
      dist_(nz_),
      best_(nz_),
      last_improve_(nz_, 0),
      arrival_(nz_, -1),
      seg_(nz_),
      base_(nz_),
      in_tolerance_(nz_, 0),
      robot_wake_(static_cast<size_t>(sim.robot_pairs_), 0),
      fiducial_wake_(static_cast<size_t>(sim.fiducial_pairs_), 0),
      moves_(nz_, 0),
      robot_near_at_(static_cast<size_t>(sim.robot_pairs_), 0),
      fiducial_near_at_(static_cast<size_t>(sim.fiducial_pairs_), 0),
      min_wake_(nz_, 0),
      order_(nz_),
      sleeping_(nz_, 0),
      shortcuts_(params_.measure_everything ? 0 : 1),
      measured_(static_cast<size_t>(sim.robot_pairs_)) {
  for (size_t k = 0; k < 9; ++k) {
    motion_[k] =
        std::abs(kMoves[k].da) * alpha_motion_ + std::abs(kMoves[k].db) * beta_motion_ + kMarginMm;
  }
}

absl::Status Simulator::Coordination::SetTargets() {
  for (size_t i = 0; i < nz_; ++i) {
    base_[i] = sim_.plane_->robots()[i].base;
    auto pose =
        InverseKinematics(params_.arms, base_[i], assignment_.targets[i], assignment_.parity[i]);
    if (!pose.ok()) {
      return absl::InvalidArgumentError(
          absl::StrFormat("robot %d: %s", i, pose.status().message()));
    }
    target_pose_[i] = *pose;
    const GridPose g = sim_.grid_.Round(*pose);
    ta_[i] = g.alpha;
    bmin_[i] = sim_.grid_.BetaMin(assignment_.parity[i]);
    bmax_[i] = sim_.grid_.BetaMax(assignment_.parity[i]);
    tb_[i] = std::clamp(g.beta, bmin_[i], bmax_[i]);
  }
  for (size_t i = 0; i < nz_; ++i) {
    in_tolerance_[i] = WithinTolerance(i);
    if (in_tolerance_[i]) arrival_[i] = 0;
    seg_[i] = ArmSegment(i, a_[i], b_[i]);
    dist_[i] = best_[i] = Distance(i, a_[i], b_[i]);
    if (dist_[i] == 0) ++on_target_;
  }
  for (size_t i = 0; i < nz_; ++i) order_[i] = static_cast<std::uint32_t>(i);
  return absl::OkStatus();
}

bool Simulator::Coordination::WithinTolerance(size_t i) const {
  // Cheap test on the rounded target first; the exact one only near the target.
  if (sim_.grid_.AlphaDistance(a_[i], ta_[i]) > 1 || std::abs(b_[i] - tb_[i]) > 1) return false;
  double da = std::fmod(std::abs(a_[i] * step_deg_ - target_pose_[i].alpha_deg), 360.0);
  da = std::min(da, 360.0 - da);
  const double db = std::abs(b_[i] * step_deg_ - target_pose_[i].beta_deg);
  return da <= step_deg_ * (1.0 + 1e-9) && db <= step_deg_ * (1.0 + 1e-9);
}

int Simulator::Coordination::CountCollisions() const {
  int c = 0;
  for (size_t i = 0; i < nz_; ++i) {
    for (const Partner& p : sim_.robot_partners_[i]) {
      if (static_cast<size_t>(p.other) > i &&
          std::sqrt(SegmentDistanceSqSameLength(seg_[i], seg_[static_cast<size_t>(p.other)],
                                                beta_sq_, inv_beta_sq_)) < two_buffer_) {
        ++c;
      }
    }
    for (const Partner& p : sim_.fiducial_partners_[i]) {
      if (PointSegmentDistanceSq(fiducials_[static_cast<size_t>(p.other)].position, seg_[i]) <
          fid_contact_ * fid_contact_) {
        ++c;
      }
    }
  }
  return c;
}

void Simulator::Coordination::Observe(int step) {
  if (!observer_) return;
  poses_.resize(nz_);
  for (size_t i = 0; i < nz_; ++i) poses_[i] = {a_[i], b_[i]};
  observer_(step, poses_);
}

void Simulator::Coordination::MoveTo(size_t i, int na, int nb, const Segment& s, int step) {
  ++result_.moves;
  ++moves_[i];
  const int old = dist_[i];
  a_[i] = na;
  b_[i] = nb;
  seg_[i] = s;
  dist_[i] = Distance(i, na, nb);
  if (dist_[i] < best_[i]) {
    best_[i] = dist_[i];
    last_improve_[i] = step + 1;
    last_progress_ = step + 1;
  }
  if (old != 0 && dist_[i] == 0) ++on_target_;
  if (old == 0 && dist_[i] != 0) --on_target_;
  const bool now = WithinTolerance(i);
  if (now && !in_tolerance_[i]) arrival_[i] = step + 1;
  in_tolerance_[i] = now;
}

GridPose Simulator::Coordination::StepTowardTarget(size_t i) const {
  const int diff = AlphaStepsUp(i);
  const int da = diff == 0 ? 0 : (diff < turn_ / 2 ? 1 : -1);
  return GridPose{AlphaPlus(a_[i], da), b_[i] + Sign(tb_[i] - b_[i])};
}

RunResult Simulator::Coordination::Run() {
  Observe(0);
  int t = 0;
  result_.stop_reason = StopReason::kTimeLimit;
  for (t = 0; t < params_.max_steps; ++t) {
    SortByPriority();
    MoveInPriorityOrder(t);
    if (params_.verify_every_step) result_.collisions += CountCollisions();
    Observe(t + 1);
    if (on_target_ == static_cast<int>(nz_)) {
      result_.stop_reason = StopReason::kAllConverged;
      ++t;
      break;
    }
    if (t + 1 - last_progress_ >= params_.deadlock_window_steps) {
      result_.stop_reason = StopReason::kDeadlock;
      ++t;
      break;
    }
  }
  return Finish(t);
}

// Priority order for this step: keys change by at most two steps a robot per step, so an
// insertion sort of last step's order costs about one pass.
void Simulator::Coordination::SortByPriority() {
  for (size_t k = 1; k < nz_; ++k) {
    const std::uint32_t r = order_[k];
    const std::uint64_t rk = PriorityKey(r);
    size_t q = k;
    while (q > 0 && PriorityKey(order_[q - 1]) > rk) {
      order_[q] = order_[q - 1];
      --q;
    }
    order_[q] = r;
  }
}

// Every robot in priority order: one none of whose pairs is due moves straight to its target,
// the others decide. A sleeping robot is left asleep; one woken by a move before its turn comes
// decides at its turn.
void Simulator::Coordination::MoveInPriorityOrder(int t) {
  for (size_t pos = 0; pos < nz_; ++pos) {
    const size_t i = order_[pos];
    if (sleeping_[i]) continue;
    if (min_wake_[i] > t) {
      MoveStraight(i, t);  // nothing within reach of it this step: straight to the target
    } else {
      Decide(i, t);
    }
  }
}

void Simulator::Coordination::Decide(size_t i, int t) {
  if (!CollectDuePairs(i, t)) {
    if (dist_[i] != 0) {
      MoveStraight(i, t);
      WakeEdgePartners();
    } else {
      sleeping_[i] = shortcuts_;  // on its target with nothing near: it stays until a partner moves
    }
    return;
  }
  int best_a = a_[i], best_b = b_[i];
  Segment best_seg = seg_[i];
  ChooseLeastPotentialMove(i, best_a, best_b, best_seg);
  const bool stays = best_a == a_[i] && best_b == b_[i];
  if (!stays) {
    MoveTo(i, best_a, best_b, best_seg, t);
    WakeEdgePartners();
  }
  UpdateWakes(i, stays, t);
  if (stays) sleeping_[i] = shortcuts_;
}

void Simulator::Coordination::WakeEdgePartners() {
  for (const int o : edge_) {
    const size_t other = static_cast<size_t>(o);
    sleeping_[other] = 0;  // decides at its turn if that is still to come
  }
}

// The due pairs, with their clearance at the current pose. A partner farther than the repulsion
// range plus one move cannot matter to any candidate move: only the others ("relevant") are
// checked for each candidate.
bool Simulator::Coordination::CollectDuePairs(size_t i, int t) {
  relevant_.clear();
  others_.clear();
  edge_.clear();
  int m = std::numeric_limits<int>::max();
  for (const Partner& p : sim_.robot_partners_[i]) {
    int& w = robot_wake_[static_cast<size_t>(p.pair)];
    if (w <= t) {
      const int left = robot_near_at_[static_cast<size_t>(p.pair)] - moves_[i] -
                       moves_[static_cast<size_t>(p.other)];
      if (left >= 3) {
        w = WakeAfterLook(t, left);  // at most two moves of the pair remain in this step
      } else if (left > 0) {
        // Not near at this turn; perhaps after this robot's move: its partner wakes then.
        if (left == 1) edge_.push_back(p.other);
      } else {
        const size_t o = static_cast<size_t>(p.other);
        double d2, u, v;
        if (!FindKept(i, p.other, p.pair, d2, u, v)) {
          ++result_.distance_checks;
          d2 = ArmDistanceSq(i, seg_[i], o, seg_[o], u, v);
          KeepMeasure(i, p.other, p.pair, d2, u, v);
        }
        const double c = std::sqrt(d2) - two_buffer_;
        (c - vmax_ <= range_ ? relevant_ : others_)
            .push_back({p.other, p.pair, false, c, d2, u, v});
      }
    }
    m = std::min(m, w);
  }
  for (const Partner& p : sim_.fiducial_partners_[i]) {
    int& w = fiducial_wake_[static_cast<size_t>(p.pair)];
    if (w <= t) {
      const int left = fiducial_near_at_[static_cast<size_t>(p.pair)] - moves_[i];
      if (left >= 1) {
        w = FiducialWakeAfterLook(t, left);
      } else {
        ++result_.distance_checks;
        const double d2 =
            PointSegmentDistanceSq(fiducials_[static_cast<size_t>(p.other)].position, seg_[i]);
        const double c = std::sqrt(d2) - fid_contact_;
        (c - vmax_ <= range_ ? relevant_ : others_)
            .push_back({p.other, p.pair, true, c, d2, 0.0, 0.0});
      }
    }
    m = std::min(m, w);
  }
  min_wake_[i] = m;  // the due pairs' new wakes (UpdateWakes) are no earlier
  return !relevant_.empty() || !others_.empty();
}

void Simulator::Coordination::ChooseLeastPotentialMove(size_t i, int& best_a, int& best_b,
                                                       Segment& best_seg) {
  const size_t n_rel = relevant_.size();
  clear_best_.resize(n_rel);
  clear_now_.resize(n_rel);
  if (n_rel == 0) {
    if (dist_[i] != 0) {
      const GridPose g = StepTowardTarget(i);
      best_a = g.alpha;
      best_b = g.beta;
      best_seg = ArmSegment(i, best_a, best_b);
    }
    return;
  }
  if (n_rel == 1) {
    ChooseAmongCandidates<true>(i, best_a, best_b, best_seg);
  } else {
    ChooseAmongCandidates<false>(i, best_a, best_b, best_seg);
  }
}

template <bool kOne>
void Simulator::Coordination::ChooseAmongCandidates(size_t i, int& best_a, int& best_b,
                                                    Segment& best_seg) {
  const size_t n_rel = kOne ? 1 : relevant_.size();
  // Candidates in order of attraction, ties in kMoves order (stay first).
  const int diff = AlphaStepsUp(i);
  const int alpha_way = diff == 0           ? kAlphaAt
                        : diff == turn_ / 2 ? kAlphaOpposite
                        : diff < turn_ / 2  ? kAlphaUp
                                            : kAlphaDown;
  const int beta_way = tb_[i] == b_[i] ? kBetaAt : tb_[i] > b_[i] ? kBetaUp : kBetaDown;
  const MoveOrder& order = kMoveOrders[static_cast<size_t>(alpha_way * 3 + beta_way)];
  const double weight = (best_[i] == 0 ? arrived_factor_ : 1.0) * att_per_step_;
  // The work saved below gives the decision, and the winner's clearances, bit for bit as if every
  // relevant pair were measured for every candidate (docs/SIMULATOR.md, "Doing only the checks
  // that can matter"):
  // - "stay" has the current pose, whose squared distances CollectDuePairs has just computed;
  // - a candidate moves every point of the beta arm by at most its own motion bound (alpha steps
  //   by the arm's reach, beta steps by the beta arm), so a pair whose clearance now exceeds
  //   the repulsion range by more than that bound (and a margin far above the distances'
  //   rounding) adds no repulsion and no collision: it is not measured, unless that candidate
  //   wins, when its exact clearance is measured for the wakes;
  // - repulsion only adds, so a candidate whose partial potential already exceeds the best is
  //   dropped before its remaining pairs are measured, and one whose potential must exceed the
  //   best (its attraction plus the repulsion of every pair at its current clearance plus the
  //   motion bound) is not measured at all.
  const bool prune = !params_.measure_everything;
  // The least repulsion any candidate can have: every clearance at its current value plus the
  // largest motion of one move. A candidate whose attraction plus this exceeds the best cannot
  // win, nor can any later one (their attraction is no less).
  double repulsion_floor = 0.0;
  if (prune) {
    const double most = alpha_motion_ + beta_motion_ + kMarginMm;
    for (size_t r = 0; r < n_rel; ++r) {
      const double c = relevant_[r].clearance + most;
      if (c < range_) {
        repulsion_floor += Repulsion(c);
      }
    }
  }
  double best_u = std::numeric_limits<double>::infinity();
  double best_bar = best_u;  // best_u plus the tolerance of the bounds below
  int best_index = -1;
  bool best_has_unmeasured = false;
  for (int m = 0; m < 9; ++m) {
    const int k = order.k[m];
    const int nb = b_[i] + kMoves[k].db;
    if (nb < bmin_[i] || nb > bmax_[i]) continue;
    const int na = AlphaPlus(a_[i], kMoves[k].da);
    // Without the shortcuts, from the pose itself (which checks the table), and every candidate.
    const double att = weight * (prune ? dist_[i] + order.delta[m] : Distance(i, na, nb));
    if (prune &&
        (att > best_u || (att == best_u && k > best_index) || att + repulsion_floor > best_bar)) {
      break;  // repulsion only adds: no later candidate can win
    }
    const Segment s = k == 0 ? seg_[i] : ArmSegment(i, na, nb);
    const double motion = motion_[static_cast<size_t>(k)];
    if (prune && best_index >= 0 && k != 0) {
      // Every clearance is at most its current value plus the motion, and at most the
      // distance of the points that were closest, moved: repulsion at least this much. A
      // candidate that must lose is not measured.
      double lower = att;
      for (size_t r = 0; r < n_rel; ++r) {
        const DuePair& dp = relevant_[r];
        double c = dp.clearance + motion;
        if (!dp.fiducial && c < range_) {
          // Closer still: the distance between the points that were closest, moved.
          const Segment& o = seg_[static_cast<size_t>(dp.other)];
          const Vec2 pnt = s.a + dp.u * (s.b - s.a), qnt = o.a + dp.v * (o.b - o.a);
          c = std::min(c, Norm(pnt - qnt) - two_buffer_ + kMarginMm);
        }
        if (c < range_) {
          lower += Repulsion(c);
        }
      }
      if (lower > best_bar) continue;
    }
    double u = att;
    bool ok = true;
    bool unmeasured = false;
    ++result_.candidates;
    for (size_t r = 0; r < n_rel; ++r) {
      const DuePair& dp = relevant_[r];
      if (prune && k != 0 && dp.clearance - motion >= range_) {
        clear_now_[r].c = std::numeric_limits<double>::quiet_NaN();  // measured if it wins
        unmeasured = true;
        continue;
      }
      double d2, pu, pv;
      if (k == 0) {
        d2 = dp.d2;
        pu = dp.u;
        pv = dp.v;
      } else {
        ++result_.distance_checks;
        d2 = PartnerDistanceSq(i, s, dp, pu, pv);
      }
      const double contact = Contact(dp);
      if (d2 <= contact * contact) {
        ok = false;
        break;
      }
      const double c = std::sqrt(d2) - contact;
      clear_now_[r] = {c, d2, pu, pv};
      if (c < range_) {
        u += Repulsion(c);
        if (prune && u > best_u) {
          ok = false;  // cannot win: the rest only adds
          break;
        }
      }
    }
    if (ok && (u < best_u || (u == best_u && k < best_index))) {
      best_u = u;
      best_bar = u + 1e-12 * (1.0 + std::abs(u));
      best_index = k;
      best_a = na;
      best_b = nb;
      best_seg = s;
      best_has_unmeasured = unmeasured;
      clear_best_.swap(clear_now_);
    }
  }
  if (best_index >= 0 && best_has_unmeasured) {
    // The winner's clearances to the pairs it did not need, for the wakes.
    for (size_t r = 0; r < n_rel; ++r) {
      if (!std::isnan(clear_best_[r].c)) continue;
      const DuePair& dp = relevant_[r];
      ++result_.distance_checks;
      double pu, pv;
      const double d2 = PartnerDistanceSq(i, best_seg, dp, pu, pv);
      clear_best_[r] = {std::sqrt(d2) - Contact(dp), d2, pu, pv};
    }
  }
  if (best_index < 0) {
    // Cannot happen while the invariant holds (staying is always collision-free); stay, and let
    // the collision count report it.
    best_a = a_[i];
    best_b = b_[i];
    best_seg = seg_[i];
    for (size_t r = 0; r < n_rel; ++r) {
      const DuePair& dp = relevant_[r];
      clear_best_[r] = {dp.clearance, dp.d2, dp.u, dp.v};
    }
  }
}

void Simulator::Coordination::KeepMeasure(size_t i, int other, int pair, double d2, double u,
                                          double v) {
  const size_t o = static_cast<size_t>(other);
  ArmMeasure& am = measured_[static_cast<size_t>(pair)];
  am.moves_lo = moves_[std::min(i, o)];
  am.moves_hi = moves_[std::max(i, o)];
  am.d2 = d2;
  am.u_lo = i < o ? u : v;
  am.u_hi = i < o ? v : u;
}

// New wakes: exact clearances for the relevant pairs, a lower bound (one move closer) for the
// others. A partner must look again when the pair next falls due, or now if this robot moved.
void Simulator::Coordination::UpdateWakes(size_t i, bool stays, int t) {
  const size_t n_rel = relevant_.size();
  for (size_t r = 0; r < n_rel; ++r) {
    DuePair& dp = relevant_[r];
    dp.clearance = clear_best_[r].c;
    // After a move, the winner's distances are the pair's distances now (kept at the
    // decision's measurement when it stays).
    if (!stays && !dp.fiducial)
      KeepMeasure(i, dp.other, dp.pair, clear_best_[r].d2, clear_best_[r].u, clear_best_[r].v);
  }
  if (!stays) {
    for (DuePair& dp : others_) dp.clearance -= vmax_;
  }
  for (const DuePair& dp : relevant_) SetWakes(i, dp, stays, t);
  for (const DuePair& dp : others_) SetWakes(i, dp, stays, t);
}

void Simulator::Coordination::SetWakes(size_t i, const DuePair& dp, bool stays, int t) {
  const int left = MovesUntilNear(dp.clearance);
  const int near_at = PairMoves(i, dp) + left;
  if (dp.fiducial) {
    fiducial_near_at_[static_cast<size_t>(dp.pair)] = near_at;
    fiducial_wake_[static_cast<size_t>(dp.pair)] = FiducialWakeAfterDecision(t, left);
    return;
  }
  robot_near_at_[static_cast<size_t>(dp.pair)] = near_at;
  robot_wake_[static_cast<size_t>(dp.pair)] = WakeAfterDecision(t, left);
  if (!stays) sleeping_[static_cast<size_t>(dp.other)] = 0;
}

RunResult Simulator::Coordination::Finish(int steps) {
  result_.steps = steps;
  if (!params_.verify_every_step) result_.collisions = CountCollisions();
  result_.robots.resize(nz_);
  for (size_t i = 0; i < nz_; ++i) {
    RobotOutcome& o = result_.robots[i];
    o.final_pose = sim_.grid_.ToPose({a_[i], b_[i]});
    o.converged = WithinTolerance(i);
    o.arrival_step = o.converged ? arrival_[i] : -1;
    o.progressing_at_end =
        !o.converged && last_improve_[i] > result_.steps - params_.deadlock_window_steps;
  }
  return std::move(result_);
}

absl::StatusOr<RunResult> Simulator::Run(const Assignment& assignment,
                                         const TrajectoryObserver& observer) const {
  const size_t nz = static_cast<size_t>(plane_->robot_count());
  if (assignment.targets.size() != nz || assignment.parity.size() != nz) {
    return absl::InvalidArgumentError(
        absl::StrFormat("assignment has %d targets and %d parities, the layout has %d robots",
                        assignment.targets.size(), assignment.parity.size(), nz));
  }
  Coordination run(*this, assignment, observer);
  ASTROCONV_RETURN_IF_ERROR(run.SetTargets());
  return run.Run();
}

}  // namespace astroconv
