#include "core/plan/optimizer.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <memory>
#include <utility>

#include "absl/strings/str_format.h"
#include "core/base/random.h"
#include "core/base/status_macros.h"
#include "core/model/features.h"

namespace astroconv {
namespace {

using Clock = std::chrono::steady_clock;

// One robot's new place in a move.
struct Change {
  int robot = 0;
  int target = kSky;
  Vec2 position;
  Parity parity = Parity::kClockwise;
  Segment arm;
};
struct Move {
  Change change[2];
  int size = 0;
};

// Robots drawn for each proposed move, the least likely to converge moved (Propose). 15,100-run
// generalized bundle, one field, 272 moves, 3 seeds: V +38.8 with 1 (uniform), +51.2 with 2,
// +54.3 with 3, +57.1 with 4, +53.5 with 6.
constexpr int kTournament = 3;

Parity Flip(Parity p) {
  return p == Parity::kClockwise ? Parity::kCounterClockwise : Parity::kClockwise;
}

}  // namespace

std::string_view OptimizeModeName(OptimizeMode mode) {
  return mode == OptimizeMode::kKeepCounts ? "keep-counts" : "trade";
}

absl::StatusOr<OptimizeMode> ParseOptimizeMode(std::string_view text) {
  if (text == "keep-counts") return OptimizeMode::kKeepCounts;
  if (text == "trade") return OptimizeMode::kTrade;
  return absl::InvalidArgumentError(
      absl::StrFormat("unknown optimizer mode '%s' (keep-counts or trade)", text));
}

// The search's state: the current assignment with everything a move's checks and its value
// need, and the moves' evaluation.
class SearchState {
 public:
  SearchState(const FastEvaluator& ev, const Field& field, const PlanGeometry& geo,
              bool free_parity, int max_batch)
      : ev_(ev),
        field_(field),
        geo_(geo),
        free_parity_(free_parity),
        n_(geo.robots()),
        ws_(ev.NewWorkspace(max_batch + 1)),
        all_placed_(static_cast<size_t>(n_), 1),
        touched_(static_cast<size_t>(n_)),
        stamp_(static_cast<size_t>(n_), 0) {
    const size_t b = static_cast<size_t>(max_batch) * static_cast<size_t>(n_);
    batch_targets_.resize(b);
    batch_parity_.resize(b);
    batch_out_.resize(b);
    ws_->set_threads(1);
    // Model i reads the targets of FeatureBuilder::Reads(i) only (its neighbourhood, and the
    // second ring for ring features), so a robot's move touches the models reading it.
    const FeatureBuilder& features = ev.bundle().features();
    for (int i = 0; i < n_; ++i)
      for (int r : features.Reads(i)) touched_[static_cast<size_t>(r)].push_back(i);
  }

  absl::Status Init(const PlannedAssignment& a) {
    ASTROCONV_RETURN_IF_ERROR(geo_.Check(a, field_));
    a_ = a;
    ASTROCONV_ASSIGN_OR_RETURN(arms_, geo_.Arms(a_));
    owner_.assign(field_.targets().size(), -1);
    counts_.assign(static_cast<size_t>(field_.priorities()), 0);
    for (int i = 0; i < n_; ++i) {
      const int t = a_.target[static_cast<size_t>(i)];
      if (t == kSky) continue;
      owner_[static_cast<size_t>(t)] = i;
      ++counts_[static_cast<size_t>(Priority(t) - 1)];
    }
    decision_.resize(static_cast<size_t>(n_));
    prob_.resize(static_cast<size_t>(n_));
    ev_.Evaluate(a_.position.data(), a_.parity.data(), 1, *ws_, decision_.data());
    for (int i = 0; i < n_; ++i)
      prob_[static_cast<size_t>(i)] = ev_.Probability(i, decision_[static_cast<size_t>(i)]);
    objective_ = Value();
    return absl::OkStatus();
  }

  // V summed afresh from the current probabilities (the running objective() adds deltas): the
  // bits AssignmentOptimizer::Objective gives the current assignment, without evaluating it
  // again (every decision value here is the one Evaluate gives, EvaluateVariants' contract).
  double Value() const {
    double v = 0.0;
    for (int i = 0; i < n_; ++i) {
      const int t = a_.target[static_cast<size_t>(i)];
      if (t != kSky) v += Weight(t) * prob_[static_cast<size_t>(i)];
    }
    return v;
  }

  int Priority(int t) const { return field_.targets()[static_cast<size_t>(t)].priority; }
  double Weight(int t) const {
    return t == kSky ? 0.0 : PriorityWeight(Priority(t), field_.priorities());
  }
  Vec2 TargetPosition(int t) const { return field_.targets()[static_cast<size_t>(t)].position; }

  // Evaluates moves[0..count) as variants of the current assignment; delta[k]: V's change.
  void EvaluateMoves(const Move* moves, int count, double* delta) {
    const size_t n = static_cast<size_t>(n_);
    reference_decision_ = decision_;
    for (int k = 0; k < count; ++k) {
      Vec2* t = &batch_targets_[static_cast<size_t>(k) * n];
      Parity* p = &batch_parity_[static_cast<size_t>(k) * n];
      std::memcpy(t, a_.position.data(), n * sizeof(Vec2));
      std::memcpy(p, a_.parity.data(), n * sizeof(Parity));
      for (int c = 0; c < moves[k].size; ++c) {
        const Change& ch = moves[k].change[c];
        t[ch.robot] = ch.position;
        p[ch.robot] = ch.parity;
      }
    }
    ev_.EvaluateVariants(a_.position.data(), a_.parity.data(), decision_.data(),
                         batch_targets_.data(), batch_parity_.data(), count, *ws_,
                         batch_out_.data());
    for (int k = 0; k < count; ++k) {
      const double* out = &batch_out_[static_cast<size_t>(k) * n];
      double d = 0.0;
      // Robots whose target changed: their weight may change too.
      for (int c = 0; c < moves[k].size; ++c) {
        const Change& ch = moves[k].change[c];
        const size_t i = static_cast<size_t>(ch.robot);
        d +=
            Weight(ch.target) * ev_.Probability(ch.robot, out[i]) - Weight(a_.target[i]) * prob_[i];
      }
      for (int i = 0; i < n_; ++i) {
        const size_t u = static_cast<size_t>(i);
        if (out[u] == decision_[u] || a_.target[u] == kSky) continue;
        bool moved = false;
        for (int c = 0; c < moves[k].size; ++c) moved |= moves[k].change[c].robot == i;
        if (moved) continue;
        d += Weight(a_.target[u]) * (ev_.Probability(i, out[u]) - prob_[u]);
      }
      delta[k] = d;
    }
  }

  // Makes move k of the last EvaluateMoves the current assignment. Several moves of one batch
  // may be applied when Compatible says so: each updates only the models it changed.
  void Apply(const Move& m, int k, double delta) {
    for (int c = 0; c < m.size; ++c) {
      const int old = a_.target[static_cast<size_t>(m.change[c].robot)];
      if (old != kSky && owner_[static_cast<size_t>(old)] == m.change[c].robot) {
        owner_[static_cast<size_t>(old)] = -1;
        --counts_[static_cast<size_t>(Priority(old) - 1)];
      }
    }
    for (int c = 0; c < m.size; ++c) {
      const Change& ch = m.change[c];
      const size_t i = static_cast<size_t>(ch.robot);
      a_.target[i] = ch.target;
      a_.position[i] = ch.position;
      a_.parity[i] = ch.parity;
      arms_[i] = ch.arm;
      if (ch.target != kSky) {
        owner_[static_cast<size_t>(ch.target)] = ch.robot;
        ++counts_[static_cast<size_t>(Priority(ch.target) - 1)];
      }
    }
    const double* out = &batch_out_[static_cast<size_t>(k) * static_cast<size_t>(n_)];
    for (int i = 0; i < n_; ++i) {
      const size_t u = static_cast<size_t>(i);
      if (out[u] != reference_decision_[u]) {
        decision_[u] = out[u];
        prob_[u] = ev_.Probability(i, out[u]);
      }
    }
    objective_ += delta;
  }

  // Starts a batch's choice of moves to apply together: none claimed yet.
  void BeginAccepting() {
    if (++epoch_ == 0) {
      std::fill(stamp_.begin(), stamp_.end(), 0u);
      epoch_ = 1;
    }
  }

  // Whether move m of the last EvaluateMoves can be applied after the moves already applied from
  // the same batch, with its evaluated delta still exact: no model it touches was touched by
  // them (so its values and theirs add up), its targets are still free, its arms clear the
  // current ones, and in keep-counts mode the counts stay. When true, claims its models.
  bool Compatible(const Move& m, OptimizeMode mode, const std::vector<int>& min_counts) {
    for (int c = 0; c < m.size; ++c)
      for (int i : touched_[static_cast<size_t>(m.change[c].robot)])
        if (stamp_[static_cast<size_t>(i)] == epoch_) return false;
    for (int c = 0; c < m.size; ++c) {
      const Change& ch = m.change[c];
      if (ch.target != kSky) {
        const int o = owner_[static_cast<size_t>(ch.target)];
        if (o >= 0 && o != m.change[0].robot && (m.size < 2 || o != m.change[1].robot))
          return false;
      }
      std::vector<int> partner;
      if (m.size == 2) partner.push_back(m.change[1 - c].robot);
      if (!geo_.ClearOfOthers(ch.robot, ch.arm, arms_, partner)) return false;
    }
    if (mode == OptimizeMode::kKeepCounts) {
      int olds[2], news[2];
      for (int c = 0; c < m.size; ++c) {
        olds[c] = a_.target[static_cast<size_t>(m.change[c].robot)];
        news[c] = m.change[c].target;
      }
      if (!CountsStay(olds, news, m.size, min_counts)) return false;
    }
    for (int c = 0; c < m.size; ++c)
      for (int i : touched_[static_cast<size_t>(m.change[c].robot)])
        stamp_[static_cast<size_t>(i)] = epoch_;
    return true;
  }

  // Whether robots giving up targets olds[0..size) (kSky: none) for news[0..size) keep every
  // priority's count at min_counts or above (keep-counts mode).
  bool CountsStay(const int* olds, const int* news, int size,
                  const std::vector<int>& min_counts) const {
    std::vector<int>& delta = delta_;
    delta.assign(counts_.size(), 0);
    for (int c = 0; c < size; ++c) {
      if (olds[c] != kSky) --delta[static_cast<size_t>(Priority(olds[c]) - 1)];
      if (news[c] != kSky) ++delta[static_cast<size_t>(Priority(news[c]) - 1)];
    }
    for (size_t k = 0; k < counts_.size(); ++k)
      if (counts_[k] + delta[k] < min_counts[k]) return false;
    return true;
  }

  // Robots i and j to targets ti and tj at their parities, as one move, when every rule holds.
  bool MoveTwo(int i, int ti, int j, int tj, Move* m) const {
    const size_t u = static_cast<size_t>(i), v = static_cast<size_t>(j);
    const auto ai = geo_.Arm(i, TargetPosition(ti), a_.parity[u]);
    const auto aj = geo_.Arm(j, TargetPosition(tj), a_.parity[v]);
    if (!ai || !aj || !geo_.Clear(*ai, *aj) || !geo_.ClearOfOthers(i, *ai, arms_, {j}) ||
        !geo_.ClearOfOthers(j, *aj, arms_, {i}))
      return false;
    m->change[0] = {i, ti, TargetPosition(ti), a_.parity[u], *ai};
    m->change[1] = {j, tj, TargetPosition(tj), a_.parity[v], *aj};
    m->size = 2;
    return true;
  }

  // A random valid move (false when the draw found none).
  bool Propose(Rng& rng, OptimizeMode mode, const std::vector<int>& min_counts, Move* m) const {
    // The robot to move: the least likely to converge of kTournament drawn at random, so that
    // the moves go where there is most to gain (a move around a robot that converges anyway
    // rarely raises V) while every robot can still be drawn.
    int i = static_cast<int>(rng.Below(static_cast<std::uint64_t>(n_)));
    for (int k = 1; k < kTournament; ++k) {
      const int o = static_cast<int>(rng.Below(static_cast<std::uint64_t>(n_)));
      if (prob_[static_cast<size_t>(o)] < prob_[static_cast<size_t>(i)]) i = o;
    }
    const size_t u = static_cast<size_t>(i);
    // 0 retarget, 1 swap, 2 sky, 3 a pair of neighbours retargeted together, 4 parity flip.
    const int kinds = free_parity_ ? 5 : 4;
    const int kind = static_cast<int>(rng.Below(static_cast<std::uint64_t>(kinds)));
    const int cur = a_.target[u];
    auto may_lose = [&](int t) {  // giving target t up keeps the counts
      return t == kSky || mode == OptimizeMode::kTrade ||
             counts_[static_cast<size_t>(Priority(t) - 1)] >
                 min_counts[static_cast<size_t>(Priority(t) - 1)];
    };
    m->size = 0;
    if (kind == 0) {  // retarget to an unused target
      const auto& reach = field_.TargetsOf(i);
      if (reach.empty()) return false;
      const int t = reach[rng.Below(reach.size())];
      if (t == cur || owner_[static_cast<size_t>(t)] >= 0) return false;
      const Parity par = free_parity_ && rng.Below(2) == 1 ? Flip(a_.parity[u]) : a_.parity[u];
      const auto arm = geo_.Arm(i, TargetPosition(t), par);
      if (!arm || !geo_.ClearOfOthers(i, *arm, arms_)) return false;
      m->change[0] = {i, t, TargetPosition(t), par, *arm};
      m->size = 1;
      if (cur == kSky || Priority(cur) == Priority(t) || may_lose(cur)) return true;
      // Keep-counts without slack in cur's priority: a robot near i that holds a target of t's
      // priority moves to an unused target of cur's, so that every count stays (an exchange of
      // priorities between neighbours; without it the counts would cut the moves apart).
      const int p_old = Priority(cur), p_new = Priority(t);
      const auto& near = geo_.Near(i);
      const size_t start = near.empty() ? 0 : rng.Below(near.size());
      for (size_t k = 0; k < near.size(); ++k) {
        const int j = near[(start + k) % near.size()];
        const size_t v = static_cast<size_t>(j);
        const int tj = a_.target[v];
        if (tj == kSky || Priority(tj) != p_new) continue;
        for (int t2 : field_.TargetsOf(j)) {
          if (t2 == t || Priority(t2) != p_old) continue;
          if (owner_[static_cast<size_t>(t2)] >= 0 && t2 != cur) continue;
          const auto arm2 = geo_.Arm(j, TargetPosition(t2), a_.parity[v]);
          if (!arm2 || !geo_.Clear(*arm, *arm2) || !geo_.ClearOfOthers(j, *arm2, arms_, {i}))
            continue;
          // i's new arm was checked against j's old one: check it without j.
          if (!geo_.ClearOfOthers(i, *arm, arms_, {j})) continue;
          m->change[1] = {j, t2, TargetPosition(t2), a_.parity[v], *arm2};
          m->size = 2;
          return true;
        }
      }
      return false;
    }
    if (kind == 1) {  // swap with the robot holding a target i reaches
      if (cur == kSky) return false;
      const auto& reach = field_.TargetsOf(i);
      if (reach.empty()) return false;
      const int t = reach[rng.Below(reach.size())];
      const int j = owner_[static_cast<size_t>(t)];
      if (j < 0 || j == i) return false;
      return MoveTwo(i, t, j, cur, m);
    }
    if (kind == 2) {  // to sky: give the target up, or a new sky position
      if (!may_lose(cur)) return false;
      const auto sky = geo_.DrawSky(i, a_.parity[u], free_parity_, arms_, all_placed_, rng, 8);
      if (!sky) return false;
      m->change[0] = {i, kSky, sky->position, sky->parity, sky->arm};
      m->size = 1;
      return true;
    }
    if (kind == 3) {  // robot i and a neighbour j, each to an unused target or the other's
      const auto& near = geo_.Near(i);
      if (near.empty()) return false;
      const int j = near[rng.Below(near.size())];
      const size_t v = static_cast<size_t>(j);
      const auto& ri = field_.TargetsOf(i);
      const auto& rj = field_.TargetsOf(j);
      if (ri.empty() || rj.empty()) return false;
      const int ti = ri[rng.Below(ri.size())], tj = rj[rng.Below(rj.size())];
      const int ci = cur, cj = a_.target[v];
      if (ti == tj || (ti == ci && tj == cj)) return false;
      auto free_for = [&](int t) {
        const int o = owner_[static_cast<size_t>(t)];
        return o < 0 || o == i || o == j;
      };
      if (!free_for(ti) || !free_for(tj)) return false;
      const int olds[2] = {ci, cj}, news[2] = {ti, tj};
      if (mode == OptimizeMode::kKeepCounts && !CountsStay(olds, news, 2, min_counts)) return false;
      return MoveTwo(i, ti, j, tj, m);
    }
    // kind 4: flip the parity in place
    const Parity par = Flip(a_.parity[u]);
    const auto arm = geo_.Arm(i, a_.position[u], par);
    if (!arm || !geo_.ClearOfOthers(i, *arm, arms_)) return false;
    m->change[0] = {i, cur, a_.position[u], par, *arm};
    m->size = 1;
    return true;
  }

  const PlannedAssignment& assignment() const { return a_; }
  const std::vector<Segment>& arms() const { return arms_; }
  const std::vector<int>& owner() const { return owner_; }
  const std::vector<int>& counts() const { return counts_; }
  const std::vector<double>& probability() const { return prob_; }
  const std::vector<char>& all_placed() const { return all_placed_; }
  double objective() const { return objective_; }

 private:
  const FastEvaluator& ev_;
  const Field& field_;
  const PlanGeometry& geo_;
  bool free_parity_;
  int n_;
  std::unique_ptr<FastEvaluator::Workspace> ws_;
  PlannedAssignment a_;
  std::vector<Segment> arms_;
  std::vector<int> owner_;
  std::vector<int> counts_;
  std::vector<double> decision_, prob_;
  double objective_ = 0.0;
  std::vector<Vec2> batch_targets_;
  std::vector<Parity> batch_parity_;
  std::vector<double> batch_out_;
  std::vector<char> all_placed_;  // DrawSky's mask: every robot's arm counts
  mutable std::vector<int> delta_;
  std::vector<double> reference_decision_;  // decision_ when the last batch was evaluated
  std::vector<std::vector<int>> touched_;   // touched_[r]: the models that read robot r
  std::vector<unsigned> stamp_;             // stamp_[i] == epoch_: model i claimed this batch
  unsigned epoch_ = 0;
};

AssignmentOptimizer::AssignmentOptimizer(const FastEvaluator& evaluator, const Field& field,
                                         const PlanGeometry& geometry, bool free_parity)
    : evaluator_(&evaluator), field_(&field), geometry_(&geometry), free_parity_(free_parity) {}

double AssignmentOptimizer::Objective(const PlannedAssignment& a,
                                      std::vector<double>* probability) const {
  const int n = geometry_->robots();
  auto ws = evaluator_->NewWorkspace(1);
  std::vector<double> d(static_cast<size_t>(n));
  evaluator_->Evaluate(a.position.data(), a.parity.data(), 1, *ws, d.data());
  double v = 0.0;
  if (probability) probability->resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double p = evaluator_->Probability(i, d[static_cast<size_t>(i)]);
    if (probability) (*probability)[static_cast<size_t>(i)] = p;
    const int t = a.target[static_cast<size_t>(i)];
    if (t != kSky)
      v +=
          PriorityWeight(field_->targets()[static_cast<size_t>(t)].priority, field_->priorities()) *
          p;
  }
  return v;
}

absl::StatusOr<OptimizeResult> AssignmentOptimizer::Optimize(
    const PlannedAssignment& initial, const OptimizerOptions& options) const {
  if (options.batch < 1 || options.batch > 64) {
    return absl::InvalidArgumentError(
        absl::StrFormat("the optimizer's batch is %d; it must be 1..64", options.batch));
  }
  if (options.max_moves < 0 || options.budget_ms < 0.0 ||
      (options.max_moves == 0 && options.budget_ms == 0.0)) {
    return absl::InvalidArgumentError(
        "the optimizer needs a budget: max_moves > 0 or budget_ms > 0");
  }
  const auto start = Clock::now();
  SearchState s(*evaluator_, *field_, *geometry_, free_parity_, options.batch);
  ASTROCONV_RETURN_IF_ERROR(s.Init(initial));
  OptimizeResult out;
  out.objective_before = s.objective();
  const std::vector<int> min_counts = s.counts();
  Rng rng(options.seed);
  std::vector<Move> moves(static_cast<size_t>(options.batch));
  std::vector<double> delta(static_cast<size_t>(options.batch));
  std::vector<int> order;
  int idle_draws = 0;
  for (;;) {
    if (options.max_moves > 0 && out.moves_tried >= options.max_moves) break;
    if (options.budget_ms > 0.0 &&
        std::chrono::duration<double, std::milli>(Clock::now() - start).count() >=
            options.budget_ms)
      break;
    int count = 0;
    const long long room =
        options.max_moves > 0 ? options.max_moves - out.moves_tried : options.batch;
    const int want = static_cast<int>(std::min<long long>(options.batch, room));
    while (count < want && idle_draws < 100000) {
      if (s.Propose(rng, options.mode, min_counts, &moves[static_cast<size_t>(count)])) {
        ++count;
        idle_draws = 0;
      } else {
        ++idle_draws;
      }
    }
    if (count == 0) break;  // no valid move left to draw
    s.EvaluateMoves(moves.data(), count, delta.data());
    out.moves_tried += count;
    ++out.evaluations;
    // The improving moves, best first (ties by draw order), each applied when it is
    // compatible with those applied before it: moves far apart touch different models, so
    // their gains add up exactly and one evaluation accepts several of them.
    order.clear();
    for (int k = 0; k < count; ++k)
      if (delta[static_cast<size_t>(k)] > 1e-12) order.push_back(k);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return delta[static_cast<size_t>(a)] > delta[static_cast<size_t>(b)];
    });
    s.BeginAccepting();
    for (int k : order) {
      const Move& m = moves[static_cast<size_t>(k)];
      if (!s.Compatible(m, options.mode, min_counts)) continue;
      s.Apply(m, k, delta[static_cast<size_t>(k)]);
      ++out.moves_accepted;
    }
  }
  out.assignment = s.assignment();
  out.objective_after = s.Value();
  out.probability = s.probability();
  out.elapsed_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return out;
}

absl::StatusOr<RepairResult> AssignmentOptimizer::Repair(const PlannedAssignment& assignment,
                                                         const std::vector<int>& deadlocked,
                                                         int changes, std::uint64_t seed,
                                                         int sky_draws) const {
  const int n = geometry_->robots();
  for (int r : deadlocked) {
    if (r < 0 || r >= n) {
      return absl::InvalidArgumentError(
          absl::StrFormat("deadlocked robot %d is not in the layout (0..%d)", r, n - 1));
    }
  }
  if (changes < 1) return absl::InvalidArgumentError("a repair makes at least one change");
  constexpr int kBatch = 32;
  SearchState s(*evaluator_, *field_, *geometry_, free_parity_, kBatch);
  ASTROCONV_RETURN_IF_ERROR(s.Init(assignment));
  RepairResult out;
  out.objective_before = s.objective();
  Rng rng(seed);
  std::vector<char> done(static_cast<size_t>(n), 0);
  for (int round = 0; round < changes; ++round) {
    // Every candidate change of the deadlocked robots that still hold a science target.
    std::vector<Move> cand;
    std::vector<RepairChange> what;
    const PlannedAssignment& a = s.assignment();
    for (int r : deadlocked) {
      const size_t u = static_cast<size_t>(r);
      if (done[u] || a.target[u] == kSky) continue;
      for (int k = 0; k < sky_draws; ++k) {
        const auto sky =
            geometry_->DrawSky(r, a.parity[u], free_parity_, s.arms(), s.all_placed(), rng, 50);
        if (!sky) continue;
        Move m;
        m.change[0] = {r, kSky, sky->position, sky->parity, sky->arm};
        m.size = 1;
        cand.push_back(m);
        what.push_back({r, true, a.target[u], kSky});
      }
      for (int t : field_->TargetsOf(r)) {
        if (t == a.target[u] || s.owner()[static_cast<size_t>(t)] >= 0) continue;
        const Vec2 p = field_->targets()[static_cast<size_t>(t)].position;
        for (int f = 0; f < (free_parity_ ? 2 : 1); ++f) {
          const Parity par = f == 0 ? a.parity[u] : Flip(a.parity[u]);
          const auto arm = geometry_->Arm(r, p, par);
          if (!arm || !geometry_->ClearOfOthers(r, *arm, s.arms())) continue;
          Move m;
          m.change[0] = {r, t, p, par, *arm};
          m.size = 1;
          cand.push_back(m);
          what.push_back({r, false, a.target[u], t});
        }
      }
    }
    if (cand.empty()) break;
    // The best candidate (it is taken even when V falls: a repair must change something).
    int best = -1;
    double best_delta = 0.0;
    std::vector<double> delta(kBatch);
    for (size_t k0 = 0; k0 < cand.size(); k0 += kBatch) {
      const int count = static_cast<int>(std::min<size_t>(kBatch, cand.size() - k0));
      s.EvaluateMoves(&cand[k0], count, delta.data());
      for (int k = 0; k < count; ++k) {
        if (best < 0 || delta[static_cast<size_t>(k)] > best_delta) {
          best = static_cast<int>(k0) + k;
          best_delta = delta[static_cast<size_t>(k)];
        }
      }
    }
    // Evaluate the chosen one again alone, so that Apply's values are its own.
    double d = 0.0;
    s.EvaluateMoves(&cand[static_cast<size_t>(best)], 1, &d);
    s.Apply(cand[static_cast<size_t>(best)], 0, d);
    done[static_cast<size_t>(what[static_cast<size_t>(best)].robot)] = 1;
    out.changes.push_back(what[static_cast<size_t>(best)]);
  }
  out.assignment = s.assignment();
  out.objective_after = s.Value();
  return out;
}

}  // namespace astroconv
