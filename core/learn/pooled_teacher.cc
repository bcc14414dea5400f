#include "core/learn/pooled_teacher.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <sstream>
#include <type_traits>
#include <unordered_set>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/base/checksum.h"
#include "core/base/status_macros.h"
#include "core/learn/bundle_score.h"

namespace astroconv {
namespace {

constexpr char kKind[] = "astroconv-pooled-teacher ";
constexpr char kMagic[] = "astroconv-pooled-teacher 1\n";   // an SVM of the interior robots
constexpr char kMagic2[] = "astroconv-pooled-teacher 2\n";  // + "model" and "scope" keys

}  // namespace

std::string_view PooledModelName(PooledModel m) { return m == PooledModel::kMlp ? "mlp" : "svm"; }

absl::StatusOr<PooledModel> ParsePooledModel(std::string_view name) {
  if (name == "svm") return PooledModel::kSvm;
  if (name == "mlp") return PooledModel::kMlp;
  return absl::InvalidArgumentError(
      absl::StrFormat("unknown pooled model '%s' (svm or mlp)", name));
}

void DatasetRunRows(const PooledNeighbourhoods& pool, const Dataset& data, int run, double* out) {
  std::vector<Vec2> targets(static_cast<size_t>(data.robots()));
  std::vector<Parity> parity(static_cast<size_t>(data.robots()));
  for (size_t u = 0; u < static_cast<size_t>(data.robots()); ++u) {
    targets[u] = data.target(run, static_cast<int>(u));
    parity[u] = data.parity(run, static_cast<int>(u));
  }
  pool.RunRows(targets.data(), parity.data(), out);
}

absl::StatusOr<PooledTeacher> TrainPooledTeacher(const Dataset& data, const FocalPlane& plane,
                                                 const FeatureBuilder& features,
                                                 const std::vector<int>& runs,
                                                 const PooledTrainParams& params,
                                                 const ParallelRunner& runner) {
  if (!HasApproachFeatures(features.options().set)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("a pooled teacher needs the approach features (the set is %s)",
                        FeatureSetName(features.options().set)));
  }
  const bool mlp = params.model == PooledModel::kMlp;
  if (runs.empty()) return absl::InvalidArgumentError("a pooled teacher needs training runs");
  if (mlp && runs.size() < 2)
    return absl::InvalidArgumentError("an MLP teacher needs >= 2 runs (one validates)");
  if (params.rows < 0 || (params.rows < 2 && !(mlp && params.rows == 0)))
    return absl::InvalidArgumentError("a pooled teacher needs >= 2 rows");
  const PooledNeighbourhoods pool(plane, features, params.scope);
  if (pool.robots().empty()) {
    return absl::InvalidArgumentError(
        params.scope == PoolScope::kInterior
            ? "the layout has no interior robot (six neighbours, each with six) to pool"
            : "the layout has no robot whose neighbours lie in lattice directions to pool");
  }
  // The MLP's validation runs: the last of `runs`, never fitted.
  size_t validation = 0;
  if (mlp) {
    validation = params.validation_runs > 0 ? static_cast<size_t>(params.validation_runs)
                                            : std::max<size_t>(1, runs.size() / 30);
    if (validation >= runs.size()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%d validation runs leave none of the %d runs to fit", validation, runs.size()));
    }
  }
  const std::vector<int> fit_runs(runs.begin(),
                                  runs.end() - static_cast<std::ptrdiff_t>(validation));
  const std::vector<int> val_runs(runs.end() - static_cast<std::ptrdiff_t>(validation), runs.end());
  // Rows drawn without replacement from runs x robots (Floyd's algorithm over the cells), in
  // cell order (by run, then robot); every cell for rows 0.
  const std::uint64_t m = pool.robots().size();
  const std::uint64_t cells = static_cast<std::uint64_t>(fit_runs.size()) * m;
  const std::uint64_t take =
      params.rows == 0 ? cells
                       : std::min<std::uint64_t>(cells, static_cast<std::uint64_t>(params.rows));
  std::vector<std::uint64_t> picked;
  if (take == cells) {
    picked.resize(cells);
    std::iota(picked.begin(), picked.end(), std::uint64_t{0});
  } else {
    std::mt19937_64 rng(params.seed);
    std::unordered_set<std::uint64_t> chosen;
    chosen.reserve(take);
    for (std::uint64_t j = cells - take; j < cells; ++j) {
      const std::uint64_t v = std::uniform_int_distribution<std::uint64_t>(0, j)(rng);
      if (!chosen.insert(v).second) chosen.insert(j);
    }
    picked.assign(chosen.begin(), chosen.end());
    std::sort(picked.begin(), picked.end());
  }
  const size_t d = static_cast<size_t>(pool.dimension());
  // The rows of `cell_list` (cells of `cell_runs`), as doubles (the SVM) or floats (the MLP).
  auto fill = [&](const std::vector<int>& cell_runs, const std::vector<std::uint64_t>& cell_list,
                  auto& out, std::vector<std::uint8_t>& labels, std::string_view stage) {
    out.resize(cell_list.size() * d);
    labels.resize(cell_list.size());
    if (cell_list.size() == cell_runs.size() * m) {
      // Every cell (in order): each run's free paths once for all its robots (RunRows).
      const int tasks = static_cast<int>(std::min<size_t>(cell_runs.size(), 256));
      return runner(stage, tasks, [&](int c) {
        const size_t begin = cell_runs.size() * static_cast<size_t>(c) / static_cast<size_t>(tasks);
        const size_t end =
            cell_runs.size() * static_cast<size_t>(c + 1) / static_cast<size_t>(tasks);
        std::vector<double> run_rows(m * d);
        for (size_t r = begin; r < end; ++r) {
          const int run = cell_runs[r];
          DatasetRunRows(pool, data, run, run_rows.data());
          for (size_t j = 0; j < m * d; ++j)
            out[r * m * d + j] =
                static_cast<std::remove_reference_t<decltype(out[0])>>(run_rows[j]);
          for (size_t k = 0; k < m; ++k)
            labels[r * m + k] = data.converged(run, pool.robots()[k]) ? 1 : 0;
        }
        return absl::OkStatus();
      });
    }
    const int chunks = static_cast<int>(std::min<size_t>(cell_list.size(), 256));
    return runner(stage, chunks, [&](int c) {
      const size_t begin = cell_list.size() * static_cast<size_t>(c) / static_cast<size_t>(chunks);
      const size_t end =
          cell_list.size() * static_cast<size_t>(c + 1) / static_cast<size_t>(chunks);
      std::vector<Vec2> targets(static_cast<size_t>(data.robots()));
      std::vector<Parity> parity(static_cast<size_t>(data.robots()));
      std::vector<double> row(d);
      for (size_t r = begin; r < end; ++r) {
        const int run = cell_runs[static_cast<size_t>(cell_list[r] / m)];
        const size_t k = static_cast<size_t>(cell_list[r] % m);
        for (int id : pool.Reads(k)) {
          targets[static_cast<size_t>(id)] = data.target(run, id);
          parity[static_cast<size_t>(id)] = data.parity(run, id);
        }
        pool.Row(k, targets.data(), parity.data(), row.data());
        for (size_t j = 0; j < d; ++j)
          out[r * d + j] = static_cast<std::remove_reference_t<decltype(out[0])>>(row[j]);
        labels[r] = data.converged(run, pool.robots()[k]) ? 1 : 0;
      }
      return absl::OkStatus();
    });
  };
  PooledTeacher t;
  t.scenario = data.header().scenario;
  t.set = features.options().set;
  t.clip_mm = features.options().clearance_clip_mm;
  t.encoding = features.encoding();
  t.arms = features.options().arms;
  t.buffer_mm = features.options().collision.buffer_mm;
  t.bases = data.header().bases;
  t.scope = params.scope;
  t.robots = pool.robots();
  t.ordered = pool.OrderedIds();
  t.training_runs = static_cast<int>(runs.size());
  t.training_checksum = data.OutcomeChecksum();
  t.rows = static_cast<int>(picked.size());
  t.seed = params.seed;
  t.model = params.model;
  t.dimension = static_cast<int>(d);
  std::vector<std::uint8_t> labels;
  if (mlp) {
    std::vector<float> rows, vrows;
    std::vector<std::uint8_t> vlabels;
    ASTROCONV_RETURN_IF_ERROR(fill(fit_runs, picked, rows, labels, "pooled rows"));
    std::vector<std::uint64_t> vcells(val_runs.size() * m);
    std::iota(vcells.begin(), vcells.end(), std::uint64_t{0});
    ASTROCONV_RETURN_IF_ERROR(fill(val_runs, vcells, vrows, vlabels, "validation rows"));
    MlpParams mp = params.mlp;
    mp.seed = params.seed;
    absl::StatusOr<MlpFit> fit = absl::UnknownError("");
    ASTROCONV_RETURN_IF_ERROR(runner("pooled MLP", 1, [&](int) {
      fit = TrainMlp(rows, labels, vrows, vlabels, static_cast<int>(d), mp, params.on_epoch,
                     params.step_runner);
      return fit.status();
    }));
    t.mlp = std::move(fit->mlp);
    t.epochs = mp.epochs;
    t.batch = mp.batch;
    t.learning_rate = mp.learning_rate;
    t.best_epoch = fit->best_epoch;
    t.validation_runs = static_cast<int>(val_runs.size());
    const MlpEpoch& best = fit->epochs[static_cast<size_t>(fit->best_epoch - 1)];
    t.validation_logloss = best.validation_logloss;
    t.validation_auc = best.validation_auc;
    return t;
  }
  std::vector<double> rows;
  ASTROCONV_RETURN_IF_ERROR(fill(fit_runs, picked, rows, labels, "pooled rows"));
  absl::StatusOr<RbfSvm> svm = absl::UnknownError("");
  ASTROCONV_RETURN_IF_ERROR(runner("pooled SVM", 1, [&](int) {
    svm = TrainRbfSvm(rows, static_cast<int>(d), labels, params.svm);
    return svm.status();
  }));
  t.sigma = params.svm.sigma;
  t.c = params.svm.c;
  t.omega1 = params.svm.omega1;
  t.gamma = svm->gamma;
  t.rho = svm->rho;
  t.coef = svm->coef;
  for (int r : svm->sv_rows) {
    const size_t at = static_cast<size_t>(r) * d;
    t.sv.insert(t.sv.end(), rows.begin() + static_cast<std::ptrdiff_t>(at),
                rows.begin() + static_cast<std::ptrdiff_t>(at + d));
  }
  return t;
}

absl::Status CheckPooledTeacherApplies(const PooledTeacher& t, const Dataset& data,
                                       const FeatureOptions& o) {
  ASTROCONV_RETURN_IF_ERROR(
      CheckSameLayout(t.bases, t.scenario, "the pooled teacher", "", data, "the runs"));
  if (o.arms.alpha_mm != t.arms.alpha_mm || o.arms.beta_mm != t.arms.beta_mm ||
      o.collision.buffer_mm != t.buffer_mm) {
    return absl::InvalidArgumentError(
        absl::StrFormat("the runs' arms (%g, %g mm, buffer %g mm) differ from the pooled "
                        "teacher's (%g, %g mm, buffer %g mm)",
                        o.arms.alpha_mm, o.arms.beta_mm, o.collision.buffer_mm, t.arms.alpha_mm,
                        t.arms.beta_mm, t.buffer_mm));
  }
  return absl::OkStatus();
}

FeatureBuilder PooledFeatureBuilder(const PooledTeacher& t, const FocalPlane& plane,
                                    const FeatureOptions& data_options) {
  FeatureOptions o = data_options;
  o.set = t.set;
  o.clearance_clip_mm = t.clip_mm;
  return FeatureBuilder(plane, t.scenario == Scenario::kGeneralized, t.encoding, o);
}

absl::StatusOr<std::vector<double>> PooledDecisions(const PooledTeacher& t, const FocalPlane& plane,
                                                    const FeatureBuilder& features,
                                                    const Dataset& data,
                                                    const std::vector<int>& runs,
                                                    const ParallelRunner& runner) {
  ASTROCONV_RETURN_IF_ERROR(CheckPooledTeacherApplies(t, data, features.options()));
  const FeatureOptions& o = features.options();
  if (o.set != t.set || o.clearance_clip_mm != t.clip_mm ||
      features.with_parity() != (t.scenario == Scenario::kGeneralized) ||
      features.encoding().clockwise != t.encoding.clockwise ||
      features.encoding().counter_clockwise != t.encoding.counter_clockwise) {
    return absl::InvalidArgumentError(
        "the features differ from the pooled teacher's (build them with PooledFeatureBuilder)");
  }
  const size_t nz = static_cast<size_t>(data.robots());
  std::vector<double> out(runs.size() * nz, std::numeric_limits<double>::quiet_NaN());
  const PooledNeighbourhoods pool(plane, features, t.scope);
  if (pool.robots() != t.robots || pool.OrderedIds() != t.ordered ||
      pool.dimension() != t.dimension) {
    return absl::InvalidArgumentError(
        "the layout's interior robots or their neighbours' order differ from those the pooled "
        "teacher was trained on");
  }
  const size_t m = pool.robots().size(), d = static_cast<size_t>(t.dimension);
  if (t.model == PooledModel::kMlp) {
    if (t.mlp.inputs() != t.dimension)
      return absl::InvalidArgumentError("the pooled MLP's inputs are not the rows' dimension");
    constexpr size_t kRunsPerTask = 16;
    const int tasks = static_cast<int>((runs.size() + kRunsPerTask - 1) / kRunsPerTask);
    ASTROCONV_RETURN_IF_ERROR(runner("pooled decisions", tasks, [&](int task) {
      const size_t r0 = static_cast<size_t>(task) * kRunsPerTask;
      const size_t r1 = std::min(runs.size(), r0 + kRunsPerTask);
      std::vector<double> q((r1 - r0) * m * d);
      for (size_t r = r0; r < r1; ++r)
        DatasetRunRows(pool, data, runs[r], q.data() + (r - r0) * m * d);
      const std::vector<float> qf(q.begin(), q.end());
      std::vector<float> logits((r1 - r0) * m);
      t.mlp.Logits(qf.data(), logits.size(), logits.data());
      for (size_t r = r0; r < r1; ++r) {
        for (size_t k = 0; k < m; ++k)
          out[r * nz + static_cast<size_t>(pool.robots()[k])] = logits[(r - r0) * m + k];
      }
      return absl::OkStatus();
    }));
    return out;
  }
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::Index nsv = static_cast<Eigen::Index>(t.coef.size());
  const Eigen::Map<const RowMajor> sv(t.sv.data(), nsv, static_cast<Eigen::Index>(d));
  const Eigen::Map<const Eigen::VectorXd> coef(t.coef.data(), nsv);
  const Eigen::VectorXd sv_norm = sv.rowwise().squaredNorm();
  // A few runs a task: every interior robot's row of each, then the kernel in blocks. The
  // distances as |x|^2 + |s|^2 - 2 x.s (one matrix product): the teacher is not served, so it
  // need not equal libsvm's summation bit for bit.
  constexpr size_t kRunsPerTask = 4;
  const int tasks = static_cast<int>((runs.size() + kRunsPerTask - 1) / kRunsPerTask);
  ASTROCONV_RETURN_IF_ERROR(runner("pooled decisions", tasks, [&](int task) {
    const size_t r0 = static_cast<size_t>(task) * kRunsPerTask;
    const size_t r1 = std::min(runs.size(), r0 + kRunsPerTask);
    RowMajor q(static_cast<Eigen::Index>((r1 - r0) * m), static_cast<Eigen::Index>(d));
    for (size_t r = r0; r < r1; ++r)
      DatasetRunRows(pool, data, runs[r], q.data() + (r - r0) * m * d);
    const Eigen::VectorXd q_norm = q.rowwise().squaredNorm();
    Eigen::VectorXd dec = Eigen::VectorXd::Constant(q.rows(), -t.rho);
    // Support vectors a block, one buffer reused (~q.rows() x 1024 doubles).
    constexpr Eigen::Index kBlock = 1024;
    Eigen::MatrixXd kernel(q.rows(),
                           std::min<Eigen::Index>(kBlock, std::max<Eigen::Index>(nsv, 1)));
    for (Eigen::Index s0 = 0; s0 < nsv; s0 += kBlock) {
      const Eigen::Index b = std::min(kBlock, nsv - s0);
      auto kb = kernel.leftCols(b);
      kb.noalias() = q * sv.middleRows(s0, b).transpose();
      for (Eigen::Index j = 0; j < b; ++j) {
        const double sn = sv_norm(s0 + j);
        kb.col(j) = ((q_norm.array() + sn - 2.0 * kb.col(j).array()).max(0.0) * -t.gamma).exp();
      }
      dec.noalias() += kb * coef.segment(s0, b);
    }
    for (size_t r = r0; r < r1; ++r) {
      for (size_t k = 0; k < m; ++k) {
        out[r * nz + static_cast<size_t>(pool.robots()[k])] =
            dec(static_cast<Eigen::Index>((r - r0) * m + k));
      }
    }
    return absl::OkStatus();
  }));
  return out;
}

namespace {

template <typename T>
void PutArray(std::string& s, const std::vector<T>& v) {
  s.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

}  // namespace

absl::Status SavePooledTeacher(PooledTeacher& t, const std::string& path) {
  const bool mlp = t.model == PooledModel::kMlp;
  if (mlp && (t.mlp.sizes.size() < 2 || t.mlp.params.size() != Mlp::ParamCount(t.mlp.sizes)))
    return absl::InvalidArgumentError("the pooled MLP's parameters do not match its layers");
  // Version 1 for what version 1 can hold (its readers know no other model or scope).
  const bool v2 = mlp || t.scope != PoolScope::kInterior;
  std::string s = v2 ? kMagic2 : kMagic;
  auto line = [&](const char* key, const std::string& value) {
    absl::StrAppendFormat(&s, "%s %s\n", key, value);
  };
  auto num = [](double v) { return absl::StrFormat("%.17g", v); };
  line("scenario", std::string(ScenarioName(t.scenario)));
  line("features", std::string(FeatureSetName(t.set)));
  line("clip_mm", num(t.clip_mm));
  line("parity_clockwise", num(t.encoding.clockwise));
  line("parity_counter_clockwise", num(t.encoding.counter_clockwise));
  line("alpha_mm", num(t.arms.alpha_mm));
  line("beta_mm", num(t.arms.beta_mm));
  line("buffer_mm", num(t.buffer_mm));
  line("training_runs", absl::StrFormat("%d", t.training_runs));
  line("training_checksum", t.training_checksum.empty() ? "-" : t.training_checksum);
  line("rows", absl::StrFormat("%d", t.rows));
  line("seed", absl::StrFormat("%d", t.seed));
  if (v2) {
    line("model", std::string(PooledModelName(t.model)));
    line("scope", std::string(PoolScopeName(t.scope)));
  }
  if (mlp) {
    line("layers", absl::StrJoin(t.mlp.sizes, ","));
    line("epochs", absl::StrFormat("%d", t.epochs));
    line("batch", absl::StrFormat("%d", t.batch));
    line("learning_rate", num(t.learning_rate));
    line("best_epoch", absl::StrFormat("%d", t.best_epoch));
    line("validation_runs", absl::StrFormat("%d", t.validation_runs));
    line("validation_logloss", num(t.validation_logloss));
    line("validation_auc", num(t.validation_auc));
    line("dimension", absl::StrFormat("%d", t.dimension));
  } else {
    line("sigma", num(t.sigma));
    line("c", num(t.c));
    line("omega1", num(t.omega1));
    line("dimension", absl::StrFormat("%d", t.dimension));
    line("gamma", num(t.gamma));
    line("rho", num(t.rho));
  }
  line("layout_robots", absl::StrFormat("%d", t.bases.size()));
  line("pooled_robots", absl::StrFormat("%d", t.robots.size()));
  if (mlp) {
    line("parameters", absl::StrFormat("%d", t.mlp.params.size()));
  } else {
    line("support_vectors", absl::StrFormat("%d", t.coef.size()));
  }
  s += "data\n";
  std::vector<double> bases;
  for (const Vec2& b : t.bases) bases.insert(bases.end(), {b.x, b.y});
  std::vector<std::int32_t> robots(t.robots.begin(), t.robots.end());
  std::vector<std::int32_t> ordered(t.ordered.begin(), t.ordered.end());
  PutArray(s, bases);
  PutArray(s, robots);
  PutArray(s, ordered);
  if (mlp) {
    PutArray(s, t.mlp.params);
  } else {
    PutArray(s, t.coef);
    PutArray(s, t.sv);
  }
  Fnv1a64 h;
  h.Update(s);
  t.checksum = h.Hex();
  s += "\nchecksum " + t.checksum + "\n";
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return absl::PermissionDeniedError(absl::StrFormat("%s: cannot write", tmp));
    f.write(s.data(), static_cast<std::streamsize>(s.size()));
    f.close();
    if (!f) return absl::DataLossError(absl::StrFormat("%s: write failed", tmp));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    return absl::PermissionDeniedError(absl::StrFormat("%s: cannot rename to %s", tmp, path));
  return absl::OkStatus();
}

bool IsPooledTeacherFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::string head(sizeof(kKind) - 1, '\0');
  f.read(head.data(), static_cast<std::streamsize>(head.size()));
  return f && head == kKind;
}

absl::StatusOr<PooledTeacher> LoadPooledTeacher(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return absl::NotFoundError(absl::StrFormat("%s: cannot open", path));
  std::stringstream buf;
  buf << f.rdbuf();
  const std::string s = buf.str();
  if (s.compare(0, sizeof(kKind) - 1, kKind) != 0)
    return absl::InvalidArgumentError(absl::StrFormat("%s: not a pooled teacher", path));
  static_assert(sizeof(kMagic) == sizeof(kMagic2));
  const bool v2 = s.compare(0, sizeof(kMagic2) - 1, kMagic2) == 0;
  if (!v2 && s.compare(0, sizeof(kMagic) - 1, kMagic) != 0) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: a pooled teacher of another format version (this build reads versions 1 and 2)",
        path));
  }
  const size_t tail = s.rfind("\nchecksum ");
  if (tail == std::string::npos || s.size() != tail + 10 + 16 + 1 || s.back() != '\n')
    return absl::DataLossError(absl::StrFormat("%s: truncated (no checksum line)", path));
  Fnv1a64 h;
  h.Update(s.data(), tail);
  PooledTeacher t;
  t.checksum = s.substr(tail + 10, 16);
  if (h.Hex() != t.checksum) {
    return absl::DataLossError(
        absl::StrFormat("%s: checksum %s, the contents give %s", path, t.checksum, h.Hex()));
  }
  const size_t data_at = s.find("\ndata\n");
  if (data_at == std::string::npos || data_at > tail)
    return absl::DataLossError(absl::StrFormat("%s: no data section", path));
  std::map<std::string, std::string> kv;
  {
    std::istringstream head(s.substr(sizeof(kMagic) - 1, data_at + 1 - (sizeof(kMagic) - 1)));
    std::string key, value;
    while (head >> key >> value) kv[key] = value;
  }
  auto get = [&](const char* key) -> absl::StatusOr<std::string> {
    auto it = kv.find(key);
    if (it == kv.end())
      return absl::DataLossError(absl::StrFormat("%s: no '%s' in the header", path, key));
    return it->second;
  };
  auto number = [&](const char* key, double& v) -> absl::Status {
    ASTROCONV_ASSIGN_OR_RETURN(std::string text, get(key));
    if (!absl::SimpleAtod(text, &v))
      return absl::DataLossError(absl::StrFormat("%s: '%s' is not a number: %s", path, key, text));
    return absl::OkStatus();
  };
  auto integer = [&](const char* key, long long& v) -> absl::Status {
    ASTROCONV_ASSIGN_OR_RETURN(std::string text, get(key));
    if (!absl::SimpleAtoi(text, &v) || v < 0)
      return absl::DataLossError(absl::StrFormat("%s: '%s' is not a count: %s", path, key, text));
    return absl::OkStatus();
  };
  ASTROCONV_ASSIGN_OR_RETURN(std::string scenario, get("scenario"));
  ASTROCONV_ASSIGN_OR_RETURN(t.scenario, ParseScenario(scenario));
  ASTROCONV_ASSIGN_OR_RETURN(std::string set, get("features"));
  ASTROCONV_ASSIGN_OR_RETURN(t.set, ParseFeatureSet(set));
  ASTROCONV_RETURN_IF_ERROR(number("clip_mm", t.clip_mm));
  ASTROCONV_RETURN_IF_ERROR(number("parity_clockwise", t.encoding.clockwise));
  ASTROCONV_RETURN_IF_ERROR(number("parity_counter_clockwise", t.encoding.counter_clockwise));
  ASTROCONV_RETURN_IF_ERROR(number("alpha_mm", t.arms.alpha_mm));
  ASTROCONV_RETURN_IF_ERROR(number("beta_mm", t.arms.beta_mm));
  ASTROCONV_RETURN_IF_ERROR(number("buffer_mm", t.buffer_mm));
  long long nsv = 0, nparams = 0;
  if (v2) {
    ASTROCONV_ASSIGN_OR_RETURN(std::string model, get("model"));
    ASTROCONV_ASSIGN_OR_RETURN(std::string scope, get("scope"));
    auto m = ParsePooledModel(model);
    auto sc = ParsePoolScope(scope);
    if (!m.ok() || !sc.ok())
      return absl::DataLossError(absl::StrFormat("%s: model '%s', scope '%s'", path, model, scope));
    t.model = *m;
    t.scope = *sc;
  }
  const bool mlp = t.model == PooledModel::kMlp;
  if (mlp) {
    ASTROCONV_ASSIGN_OR_RETURN(std::string layers, get("layers"));
    auto sizes = ParseMlpWidths(layers);
    if (!sizes.ok())
      return absl::DataLossError(absl::StrFormat("%s: bad layers '%s'", path, layers));
    t.mlp.sizes = *std::move(sizes);
    long long epochs, batch, best, vruns;
    ASTROCONV_RETURN_IF_ERROR(integer("epochs", epochs));
    ASTROCONV_RETURN_IF_ERROR(integer("batch", batch));
    ASTROCONV_RETURN_IF_ERROR(integer("best_epoch", best));
    ASTROCONV_RETURN_IF_ERROR(integer("validation_runs", vruns));
    ASTROCONV_RETURN_IF_ERROR(integer("parameters", nparams));
    ASTROCONV_RETURN_IF_ERROR(number("learning_rate", t.learning_rate));
    ASTROCONV_RETURN_IF_ERROR(number("validation_logloss", t.validation_logloss));
    ASTROCONV_RETURN_IF_ERROR(number("validation_auc", t.validation_auc));
    if (epochs > 1000000 || batch > 100000000 || best > epochs || vruns > 100000000)
      return absl::DataLossError(absl::StrFormat("%s: inconsistent training record", path));
    t.epochs = static_cast<int>(epochs);
    t.batch = static_cast<int>(batch);
    t.best_epoch = static_cast<int>(best);
    t.validation_runs = static_cast<int>(vruns);
  } else {
    ASTROCONV_RETURN_IF_ERROR(number("sigma", t.sigma));
    ASTROCONV_RETURN_IF_ERROR(number("c", t.c));
    ASTROCONV_RETURN_IF_ERROR(number("omega1", t.omega1));
    ASTROCONV_RETURN_IF_ERROR(number("gamma", t.gamma));
    ASTROCONV_RETURN_IF_ERROR(number("rho", t.rho));
    ASTROCONV_RETURN_IF_ERROR(integer("support_vectors", nsv));
  }
  ASTROCONV_ASSIGN_OR_RETURN(t.training_checksum, get("training_checksum"));
  long long runs, rows, dim, nz, m;
  std::uint64_t seed;
  ASTROCONV_RETURN_IF_ERROR(integer("training_runs", runs));
  ASTROCONV_RETURN_IF_ERROR(integer("rows", rows));
  {
    ASTROCONV_ASSIGN_OR_RETURN(std::string text, get("seed"));
    if (!absl::SimpleAtoi(text, &seed))
      return absl::DataLossError(absl::StrFormat("%s: 'seed' is not a seed: %s", path, text));
  }
  ASTROCONV_RETURN_IF_ERROR(integer("dimension", dim));
  ASTROCONV_RETURN_IF_ERROR(integer("layout_robots", nz));
  ASTROCONV_RETURN_IF_ERROR(integer("pooled_robots", m));
  if (dim != PooledNeighbourhoods::RowDimension(t.scenario == Scenario::kGeneralized, t.set,
                                                t.scope) ||
      m > nz || nz > 1000000 || nsv > 100000000 || nparams > 100000000)
    return absl::DataLossError(absl::StrFormat(
        "%s: inconsistent sizes (dimension %d, %d of %d robots, %d SVs)", path, dim, m, nz, nsv));
  if (mlp && (t.mlp.sizes.size() < 2 || t.mlp.sizes.front() != dim || t.mlp.sizes.back() != 1 ||
              static_cast<size_t>(nparams) != Mlp::ParamCount(t.mlp.sizes))) {
    return absl::DataLossError(absl::StrFormat(
        "%s: the MLP's layers do not fit (dimension %d, %d parameters)", path, dim, nparams));
  }
  t.training_runs = static_cast<int>(runs);
  t.rows = static_cast<int>(rows);
  t.seed = seed;
  t.dimension = static_cast<int>(dim);
  const size_t begin = data_at + 6;
  const size_t bytes = static_cast<size_t>(nz) * 2 * sizeof(double) +
                       static_cast<size_t>(m) * 8 * sizeof(std::int32_t) +
                       static_cast<size_t>(nsv) * sizeof(double) * static_cast<size_t>(1 + dim) +
                       static_cast<size_t>(nparams) * sizeof(float);
  if (tail - begin != bytes) {
    return absl::DataLossError(
        absl::StrFormat("%s: %d bytes of data, the header says %d", path, tail - begin, bytes));
  }
  const char* p = s.data() + begin;
  auto take = [&p](auto& v, size_t count) {
    v.resize(count);
    std::memcpy(v.data(), p, count * sizeof(v[0]));
    p += count * sizeof(v[0]);
  };
  std::vector<double> bases;
  std::vector<std::int32_t> robots;
  take(bases, static_cast<size_t>(nz) * 2);
  take(robots, static_cast<size_t>(m));
  std::vector<std::int32_t> ordered;
  take(ordered, static_cast<size_t>(m) * 7);
  take(t.coef, static_cast<size_t>(nsv));
  take(t.sv, static_cast<size_t>(nsv * dim));
  take(t.mlp.params, static_cast<size_t>(nparams));
  for (size_t i = 0; i < static_cast<size_t>(nz); ++i)
    t.bases.push_back({bases[2 * i], bases[2 * i + 1]});
  for (std::int32_t r : robots) {
    if (r < 0 || r >= nz)
      return absl::DataLossError(absl::StrFormat("%s: pooled robot %d out of range", path, r));
    t.robots.push_back(r);
  }
  for (size_t k = 0; k < ordered.size(); ++k) {
    const std::int32_t r = ordered[k];
    // -1: no neighbour in that direction, in a pool of all robots (never the robot itself).
    const bool none = r == -1 && t.scope == PoolScope::kAll && k % 7 != 0;
    if ((r < 0 || r >= nz) && !none)
      return absl::DataLossError(absl::StrFormat("%s: neighbour %d out of range", path, r));
    t.ordered.push_back(r);
  }
  // Values the checksum cannot vouch for: a file written by something else.
  bool finite = std::isfinite(t.rho);
  for (double v : t.coef) finite = finite && std::isfinite(v);
  for (double v : t.sv) finite = finite && std::isfinite(v);
  for (float v : t.mlp.params) finite = finite && std::isfinite(v);
  if ((!mlp && (!(t.gamma > 0.0) || !std::isfinite(t.gamma))) || !(t.clip_mm > kApproachFloorMm) ||
      !std::isfinite(t.clip_mm) || !finite) {
    return absl::DataLossError(absl::StrFormat(
        "%s: invalid values (gamma %g, clip %g mm, or a coefficient or feature not finite)", path,
        t.gamma, t.clip_mm));
  }
  return t;
}

}  // namespace astroconv
