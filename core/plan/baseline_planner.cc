#include "core/plan/baseline_planner.h"

#include <Cbc_C_Interface.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <thread>

#include "absl/strings/str_format.h"
#include "core/base/mutex.h"
#include "core/base/random.h"

namespace astroconv {
namespace {

// CBC's C interface drives CbcMain1, whose parameters live in process-wide state: one solve at a
// time in a process.
Mutex& CbcMutex() {
  static Mutex* m = new Mutex;
  return *m;
}

struct Choice {
  int robot;
  int target;
  Parity parity;
  Segment arm;
};

}  // namespace

std::vector<int> CountPerPriority(const PlannedAssignment& a, const Field& field) {
  std::vector<int> counts(static_cast<size_t>(field.priorities()), 0);
  for (int t : a.target) {
    if (t != kSky)
      ++counts[static_cast<size_t>(field.targets()[static_cast<size_t>(t)].priority - 1)];
  }
  return counts;
}

double AssignedValue(const PlannedAssignment& a, const Field& field) {
  double v = 0.0;
  for (int t : a.target) {
    if (t != kSky)
      v += PriorityWeight(field.targets()[static_cast<size_t>(t)].priority, field.priorities());
  }
  return v;
}

absl::Status PlaceSky(PlannedAssignment& a, const PlanGeometry& geometry, Parity parity,
                      bool free_parity, Rng& rng) {
  const int n = geometry.robots();
  std::vector<Segment> arms(static_cast<size_t>(n));
  std::vector<char> placed(static_cast<size_t>(n), 0);
  std::vector<int> sky;
  for (int i = 0; i < n; ++i) {
    const size_t k = static_cast<size_t>(i);
    if (a.target[k] == kSky) {
      sky.push_back(i);
      continue;
    }
    const auto arm = geometry.Arm(i, a.position[k], a.parity[k]);
    if (!arm)
      return absl::InternalError(absl::StrFormat("robot %d: its target is out of reach", i));
    arms[k] = *arm;
    placed[k] = 1;
  }
  for (size_t k = sky.size(); k > 1; --k) std::swap(sky[k - 1], sky[rng.Below(k)]);
  for (int i : sky) {
    const size_t k = static_cast<size_t>(i);
    auto s = geometry.DrawSky(i, parity, free_parity, arms, placed, rng, 2000);
    if (!s) {
      return absl::InternalError(
          absl::StrFormat("robot %d: no sky position clear of its neighbours in 2000 draws", i));
    }
    a.position[k] = s->position;
    a.parity[k] = s->parity;
    arms[k] = s->arm;
    placed[k] = 1;
  }
  return absl::OkStatus();
}

absl::StatusOr<BaselineResult> PlanBaseline(const Field& field, const PlanGeometry& geometry,
                                            const BaselineOptions& options) {
  if (!(options.time_limit_s > 0.0)) {
    return absl::InvalidArgumentError("the baseline's time limit must be > 0 s");
  }
  const int n = geometry.robots();
  if (field.robots() != n) {
    return absl::InvalidArgumentError(
        absl::StrFormat("the field is for %d robots; the layout has %d", field.robots(), n));
  }
  const auto started = std::chrono::steady_clock::now();
  Rng rng(options.seed);
  // The choices: (robot, reachable target, parity) whose arm clears the fiducials.
  std::vector<Choice> choices;
  std::vector<std::vector<int>> of_robot(static_cast<size_t>(n));
  const Parity parities[2] = {Parity::kClockwise, Parity::kCounterClockwise};
  for (int i = 0; i < n; ++i) {
    for (int t : field.TargetsOf(i)) {
      for (Parity p : parities) {
        if (!options.free_parity && p != options.parity) continue;
        const auto arm = geometry.Arm(i, field.targets()[static_cast<size_t>(t)].position, p);
        if (!arm) continue;
        of_robot[static_cast<size_t>(i)].push_back(static_cast<int>(choices.size()));
        choices.push_back({i, t, p, *arm});
      }
    }
  }
  // Rows: one per robot and per target with two or more choices, one per colliding pair.
  std::vector<std::vector<int>> rows;
  for (const auto& c : of_robot)
    if (c.size() > 1) rows.push_back(c);
  std::vector<std::vector<int>> of_target(field.targets().size());
  for (size_t v = 0; v < choices.size(); ++v)
    of_target[static_cast<size_t>(choices[v].target)].push_back(static_cast<int>(v));
  for (const auto& c : of_target) {
    // Two choices of one robot for one target (free parity) are already in the robot's row.
    bool distinct = false;
    for (int v : c)
      distinct |= choices[static_cast<size_t>(v)].robot != choices[static_cast<size_t>(c[0])].robot;
    if (distinct) rows.push_back(c);
  }
  // Collisions: for choice u of robot i and a robot j near it, u and every choice of j that
  // collides with u exclude each other: x_u + sum over those v of x_v <= 1 (valid because j
  // takes at most one choice; stronger than a row per colliding pair, so the LP bound is
  // tighter and CBC proves optimality sooner).
  int conflicts = 0;
  std::vector<std::vector<int>> conflict_of(choices.size());  // for the greedy start
  for (int i = 0; i < n; ++i) {
    for (int j : geometry.Near(i)) {
      for (int u : of_robot[static_cast<size_t>(i)]) {
        std::vector<int> row{u};
        const Choice& cu = choices[static_cast<size_t>(u)];
        for (int v : of_robot[static_cast<size_t>(j)]) {
          const Choice& cv = choices[static_cast<size_t>(v)];
          if (cu.target == cv.target) continue;  // the target's row
          if (!geometry.Clear(cu.arm, cv.arm)) {
            row.push_back(v);
            conflict_of[static_cast<size_t>(u)].push_back(v);
            if (i < j) ++conflicts;
          }
        }
        if (row.size() > 1) rows.push_back(std::move(row));
      }
    }
  }
  // A greedy assignment, the solver's start (and the answer should it find none in its time):
  // choices by weight, ties in random order, each taken when its robot, its target and every
  // choice it collides with are free.
  std::vector<int> order(choices.size());
  std::iota(order.begin(), order.end(), 0);
  for (size_t k = order.size(); k > 1; --k) std::swap(order[k - 1], order[rng.Below(k)]);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return field.targets()[static_cast<size_t>(choices[static_cast<size_t>(a)].target)].priority <
           field.targets()[static_cast<size_t>(choices[static_cast<size_t>(b)].target)].priority;
  });
  std::vector<char> robot_used(static_cast<size_t>(n), 0), target_used(field.targets().size(), 0),
      blocked(choices.size(), 0);
  std::vector<int> greedy;
  for (int v : order) {
    const Choice& c = choices[static_cast<size_t>(v)];
    if (robot_used[static_cast<size_t>(c.robot)] || target_used[static_cast<size_t>(c.target)] ||
        blocked[static_cast<size_t>(v)])
      continue;
    greedy.push_back(v);
    robot_used[static_cast<size_t>(c.robot)] = 1;
    target_used[static_cast<size_t>(c.target)] = 1;
    for (int w : conflict_of[static_cast<size_t>(v)]) blocked[static_cast<size_t>(w)] = 1;
  }
  const int cols = static_cast<int>(choices.size());
  std::vector<double> obj(static_cast<size_t>(cols));
  for (int v = 0; v < cols; ++v) {
    const FieldTarget& t =
        field.targets()[static_cast<size_t>(choices[static_cast<size_t>(v)].target)];
    obj[static_cast<size_t>(v)] =
        PriorityWeight(t.priority, field.priorities()) + 1e-3 * rng.Uniform();
  }
  // Column-major matrix.
  std::vector<std::vector<int>> col_rows(static_cast<size_t>(cols));
  for (size_t r = 0; r < rows.size(); ++r)
    for (int v : rows[r]) col_rows[static_cast<size_t>(v)].push_back(static_cast<int>(r));
  std::vector<CoinBigIndex> start(static_cast<size_t>(cols) + 1, 0);
  std::vector<int> index;
  for (int v = 0; v < cols; ++v) {
    for (int r : col_rows[static_cast<size_t>(v)]) index.push_back(r);
    start[static_cast<size_t>(v) + 1] = static_cast<CoinBigIndex>(index.size());
  }
  std::vector<double> value(index.size(), 1.0);
  std::vector<double> col_lb(static_cast<size_t>(cols), 0.0),
      col_ub(static_cast<size_t>(cols), 1.0);
  std::vector<double> row_lb(rows.size(), -std::numeric_limits<double>::infinity()),
      row_ub(rows.size(), 1.0);

  BaselineResult out;
  out.variables = cols;
  out.conflicts = conflicts;
  std::vector<double> x(static_cast<size_t>(cols), 0.0);
  double bound = 0.0;
  if (cols > 0) {
    MutexLock lock(&CbcMutex());
    Cbc_Model* m = Cbc_newModel();
    Cbc_loadProblem(m, cols, static_cast<int>(rows.size()), start.data(), index.data(),
                    value.data(), col_lb.data(), col_ub.data(), obj.data(), row_lb.data(),
                    row_ub.data());
    for (int v = 0; v < cols; ++v) Cbc_setInteger(m, v);
    Cbc_setObjSense(m, -1.0);  // maximise
    Cbc_setLogLevel(m, 0);
    // CBC counts its limit in the process's CPU time, which other threads (a planner-bench
    // simulating beside it) use up too: the budget is the limit times the cores, so that no
    // other thread cuts a solve short (alone, CBC may then run past the limit). Its wall-clock
    // mode (timeMode elapsed) is not used: with it, the same problem stopped early and gave
    // different answers from one run to the next.
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    Cbc_setMaximumSeconds(m, options.time_limit_s * cores);
    Cbc_setAllowableFractionGap(m, 1e-9);
    const std::vector<double> ones(greedy.size(), 1.0);
    Cbc_setMIPStartI(m, static_cast<int>(greedy.size()), greedy.data(), ones.data());
    Cbc_solve(m);
    const double* sol = Cbc_bestSolution(m);
    if (sol != nullptr) {
      std::copy(sol, sol + cols, x.begin());
      out.optimal = Cbc_isProvenOptimal(m) != 0;
      bound = Cbc_getBestPossibleObjValue(m);
    } else {  // no solution in the time limit: the greedy start, and the LP bound unknown
      for (int v : greedy) x[static_cast<size_t>(v)] = 1.0;
      bound = std::numeric_limits<double>::infinity();
    }
    Cbc_deleteModel(m);
  }
  PlannedAssignment& a = out.assignment;
  a.target.assign(static_cast<size_t>(n), kSky);
  a.position.assign(static_cast<size_t>(n), Vec2{});
  a.parity.assign(static_cast<size_t>(n), options.parity);
  double perturbed = 0.0;
  for (int v = 0; v < cols; ++v) {
    if (x[static_cast<size_t>(v)] < 0.5) continue;
    const Choice& c = choices[static_cast<size_t>(v)];
    const size_t k = static_cast<size_t>(c.robot);
    a.target[k] = c.target;
    a.position[k] = field.targets()[static_cast<size_t>(c.target)].position;
    a.parity[k] = c.parity;
    perturbed += obj[static_cast<size_t>(v)];
  }
  out.value = AssignedValue(a, field);
  // The bound on the perturbed objective, less the perturbation the solution carries, bounds
  // the value to within 1e-3 per robot; it is reported as the solver gives it.
  out.bound = cols > 0 ? std::max(out.value, bound - (perturbed - out.value)) : 0.0;
  if (!std::isfinite(out.bound)) out.bound = out.value;  // unknown: reported as no gap known
  out.gap = out.optimal || out.value <= 0.0 ? 0.0 : (out.bound - out.value) / out.value;
  auto status = PlaceSky(a, geometry, options.parity, options.free_parity, rng);
  if (!status.ok()) return status;
  out.per_priority = CountPerPriority(a, field);
  out.science = static_cast<int>(
      std::count_if(a.target.begin(), a.target.end(), [](int t) { return t != kSky; }));
  out.solve_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return out;
}

absl::StatusOr<PlannedAssignment> BaselineVariant(const PlannedAssignment& baseline,
                                                  const Field& field, const PlanGeometry& geometry,
                                                  Parity parity, bool free_parity,
                                                  std::uint64_t seed, int exchanges) {
  PlannedAssignment a = baseline;
  auto arms_or = geometry.Arms(a);
  if (!arms_or.ok()) return arms_or.status();
  std::vector<Segment> arms = std::move(*arms_or);
  const int n = geometry.robots();
  std::vector<int> owner(field.targets().size(), -1);
  for (int i = 0; i < n; ++i)
    if (a.target[static_cast<size_t>(i)] != kSky)
      owner[static_cast<size_t>(a.target[static_cast<size_t>(i)])] = i;
  Rng rng(seed);
  auto priority = [&](int t) { return field.targets()[static_cast<size_t>(t)].priority; };
  auto pos = [&](int t) { return field.targets()[static_cast<size_t>(t)].position; };
  for (int done = 0, draws = 0; done < exchanges && draws < 100 * exchanges + 1000; ++draws) {
    const int i = static_cast<int>(rng.Below(static_cast<std::uint64_t>(n)));
    const size_t u = static_cast<size_t>(i);
    const int cur = a.target[u];
    const auto& reach = field.TargetsOf(i);
    if (cur == kSky || reach.size() < 2) continue;
    const int t = reach[rng.Below(reach.size())];
    if (t == cur) continue;
    const int j = owner[static_cast<size_t>(t)];
    if (j < 0) {  // retarget, same priority
      if (priority(t) != priority(cur)) continue;
      const auto arm = geometry.Arm(i, pos(t), a.parity[u]);
      if (!arm || !geometry.ClearOfOthers(i, *arm, arms)) continue;
      owner[static_cast<size_t>(cur)] = -1;
      owner[static_cast<size_t>(t)] = i;
      a.target[u] = t;
      a.position[u] = pos(t);
      arms[u] = *arm;
    } else {  // swap
      const size_t v = static_cast<size_t>(j);
      const auto ai = geometry.Arm(i, pos(t), a.parity[u]);
      const auto aj = geometry.Arm(j, pos(cur), a.parity[v]);
      if (!ai || !aj || !geometry.Clear(*ai, *aj) || !geometry.ClearOfOthers(i, *ai, arms, {j}) ||
          !geometry.ClearOfOthers(j, *aj, arms, {i}))
        continue;
      owner[static_cast<size_t>(cur)] = j;
      owner[static_cast<size_t>(t)] = i;
      a.target[u] = t;
      a.position[u] = pos(t);
      arms[u] = *ai;
      a.target[v] = cur;
      a.position[v] = pos(cur);
      arms[v] = *aj;
    }
    ++done;
  }
  if (absl::Status s = PlaceSky(a, geometry, parity, free_parity, rng); !s.ok()) return s;
  return a;
}

}  // namespace astroconv
