#include "core/learn/mlp.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <random>

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "core/base/status_macros.h"
#include "core/learn/metrics.h"

namespace astroconv {
namespace {

using Matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vector = Eigen::Matrix<float, 1, Eigen::Dynamic>;
using MatrixMap = Eigen::Map<Matrix>;
using ConstMatrixMap = Eigen::Map<const Matrix>;
using VectorMap = Eigen::Map<Vector>;
using ConstVectorMap = Eigen::Map<const Vector>;

// Where layer k's W and b start in the parameter vector.
struct Offsets {
  std::vector<size_t> w, b;
};

Offsets LayerOffsets(const std::vector<int>& sizes) {
  Offsets o;
  size_t at = 0;
  for (size_t k = 0; k + 1 < sizes.size(); ++k) {
    o.w.push_back(at);
    at += static_cast<size_t>(sizes[k]) * static_cast<size_t>(sizes[k + 1]);
    o.b.push_back(at);
    at += static_cast<size_t>(sizes[k + 1]);
  }
  return o;
}

// The forward pass: acts[0] holds the input rows; acts[k + 1] gets layer k's output (ReLU but
// for the last, the logits).
void Forward(const Mlp& mlp, const Offsets& o, std::vector<Matrix>& acts) {
  const std::vector<int>& sizes = mlp.sizes;
  const size_t layers = sizes.size() - 1;
  acts.resize(layers + 1);
  for (size_t k = 0; k < layers; ++k) {
    const ConstMatrixMap w(mlp.params.data() + o.w[k], sizes[k], sizes[k + 1]);
    const ConstVectorMap bias(mlp.params.data() + o.b[k], sizes[k + 1]);
    acts[k + 1].noalias() = acts[k] * w;
    acts[k + 1].rowwise() += bias;
    if (k + 1 < layers) acts[k + 1] = acts[k + 1].cwiseMax(0.0f);
  }
}

// log(1 + e^z) - y z, without overflow.
double LogLoss(float z, std::uint8_t y) {
  const double zd = z;
  return std::max(zd, 0.0) + std::log1p(std::exp(-std::abs(zd))) - (y ? zd : 0.0);
}

}  // namespace

absl::StatusOr<std::vector<int>> ParseMlpWidths(std::string_view text) {
  std::vector<int> widths;
  for (absl::string_view w : absl::StrSplit(absl::string_view(text.data(), text.size()), ',')) {
    int v = 0;
    if (!absl::SimpleAtoi(w, &v) || v < 1 || v > kMaxMlpWidth) {
      return absl::InvalidArgumentError(
          absl::StrFormat("'%s' is not a list of widths in [1, %d]", text, kMaxMlpWidth));
    }
    widths.push_back(v);
  }
  return widths;
}

absl::StatusOr<MlpFit> TrainMlp(const std::vector<float>& rows,
                                const std::vector<std::uint8_t>& labels,
                                const std::vector<float>& validation_rows,
                                const std::vector<std::uint8_t>& validation_labels, int inputs,
                                const MlpParams& p,
                                const std::function<void(int, const MlpEpoch&)>& on_epoch,
                                const ParallelRunner& runner) {
  if (inputs < 1) return absl::InvalidArgumentError("an MLP needs >= 1 input");
  const size_t d = static_cast<size_t>(inputs);
  const size_t n = labels.size(), nv = validation_labels.size();
  if (n == 0 || nv == 0)
    return absl::InvalidArgumentError("an MLP needs training and validation rows");
  if (rows.size() != n * d || validation_rows.size() != nv * d)
    return absl::InvalidArgumentError("the rows do not match the labels and the input count");
  if (p.hidden.empty() || p.epochs < 1 || p.batch < 1 || !(p.learning_rate > 0.0) ||
      !std::isfinite(p.learning_rate))
    return absl::InvalidArgumentError(
        "an MLP needs >= 1 hidden layer, >= 1 epoch, a batch >= 1 and a positive learning rate");
  for (int h : p.hidden) {
    if (h < 1 || h > kMaxMlpWidth)
      return absl::InvalidArgumentError(
          absl::StrFormat("hidden widths must be in [1, %d]", kMaxMlpWidth));
  }

  MlpFit fit;
  Mlp& mlp = fit.mlp;
  mlp.sizes = {inputs};
  mlp.sizes.insert(mlp.sizes.end(), p.hidden.begin(), p.hidden.end());
  mlp.sizes.push_back(1);
  const std::vector<int>& sizes = mlp.sizes;
  const size_t layers = sizes.size() - 1;
  const Offsets o = LayerOffsets(sizes);
  mlp.params.assign(Mlp::ParamCount(sizes), 0.0f);
  std::mt19937_64 rng(p.seed);
  // He initialization of the weights, zero biases.
  for (size_t k = 0; k < layers; ++k) {
    std::normal_distribution<float> normal(0.0f, std::sqrt(2.0f / static_cast<float>(sizes[k])));
    const size_t count = static_cast<size_t>(sizes[k]) * static_cast<size_t>(sizes[k + 1]);
    for (size_t i = 0; i < count; ++i) mlp.params[o.w[k] + i] = normal(rng);
  }
  std::vector<float> m1(mlp.params.size()), m2(mlp.params.size());
  std::vector<float> best = mlp.params;
  double best_loss = std::numeric_limits<double>::infinity();

  const size_t batch = std::min(static_cast<size_t>(p.batch), n);
  const size_t steps_per_epoch = n / batch;
  const double total = static_cast<double>(steps_per_epoch) * p.epochs;
  constexpr double kBeta1 = 0.9, kBeta2 = 0.999, kEps = 1e-8;
  double beta1_t = 1.0, beta2_t = 1.0;
  size_t step = 0;
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  // Each batch in kParts parts, each part's gradient on its own (in parallel when the runner
  // has threads), summed in part order: the same bits on any number of threads.
  constexpr size_t kParts = 2;
  struct Part {
    std::vector<Matrix> acts;  // acts[0] the input, acts[k] layer k's output
    Matrix g, g_prev;
    std::vector<float> grad;
  };
  std::vector<Part> parts(kParts);
  for (Part& part : parts) {
    part.acts.resize(layers + 1);
    part.grad.resize(mlp.params.size());
  }
  auto part_gradient = [&](size_t q, const size_t* idx) {
    Part& part = parts[q];
    const size_t begin = batch * q / kParts, end = batch * (q + 1) / kParts;
    const auto count = static_cast<Eigen::Index>(end - begin);
    Matrix& x = part.acts[0];
    x.resize(count, inputs);
    for (size_t i = begin; i < end; ++i)
      x.row(static_cast<Eigen::Index>(i - begin)) = ConstVectorMap(&rows[idx[i] * d], inputs);
    Forward(mlp, o, part.acts);
    // d loss / d logit = sigmoid(z) - y, averaged over the whole batch.
    Matrix& g = part.g;
    g.resize(count, 1);
    for (Eigen::Index i = 0; i < count; ++i) {
      const float z = part.acts[layers](i, 0);
      g(i, 0) = (1.0f / (1.0f + std::exp(-z)) -
                 (labels[idx[begin + static_cast<size_t>(i)]] ? 1.0f : 0.0f)) /
                static_cast<float>(batch);
    }
    for (size_t k = layers; k-- > 0;) {
      MatrixMap gw(part.grad.data() + o.w[k], sizes[k], sizes[k + 1]);
      VectorMap gb(part.grad.data() + o.b[k], sizes[k + 1]);
      gw.noalias() = part.acts[k].transpose() * g;
      gb = g.colwise().sum();
      if (k > 0) {
        const ConstMatrixMap w(mlp.params.data() + o.w[k], sizes[k], sizes[k + 1]);
        part.g_prev.noalias() = g * w.transpose();
        g = (part.acts[k].array() > 0.0f).select(part.g_prev, 0.0f);
      }
    }
  };
  std::vector<float> vlogits(nv);
  std::vector<double> vscores(nv);
  for (int epoch = 1; epoch <= p.epochs; ++epoch) {
    const auto start = std::chrono::steady_clock::now();
    std::shuffle(order.begin(), order.end(), rng);
    for (size_t s = 0; s < steps_per_epoch; ++s) {
      const size_t* idx = &order[s * batch];
      ASTROCONV_RETURN_IF_ERROR(runner("MLP step", static_cast<int>(kParts), [&](int q) {
        part_gradient(static_cast<size_t>(q), idx);
        return absl::OkStatus();
      }));
      ++step;
      beta1_t *= kBeta1;
      beta2_t *= kBeta2;
      const double lr = p.learning_rate * 0.5 *
                        (1.0 + std::cos(std::numbers::pi * static_cast<double>(step) / total));
      const float a = static_cast<float>(lr / (1.0 - beta1_t));
      const float c2 = static_cast<float>(1.0 / (1.0 - beta2_t));
      const std::vector<float>& g0 = parts[0].grad;
      const std::vector<float>& g1 = parts[1].grad;
      for (size_t i = 0; i < mlp.params.size(); ++i) {
        const float gi = g0[i] + g1[i];
        m1[i] = static_cast<float>(kBeta1) * m1[i] + static_cast<float>(1.0 - kBeta1) * gi;
        m2[i] = static_cast<float>(kBeta2) * m2[i] + static_cast<float>(1.0 - kBeta2) * gi * gi;
        mlp.params[i] -= a * m1[i] / (std::sqrt(m2[i] * c2) + static_cast<float>(kEps));
      }
    }
    mlp.Logits(validation_rows.data(), nv, vlogits.data());
    MlpEpoch e;
    double loss = 0.0;
    bool finite = true;
    for (size_t i = 0; i < nv; ++i) {
      finite = finite && std::isfinite(vlogits[i]);
      loss += LogLoss(vlogits[i], validation_labels[i]);
      vscores[i] = vlogits[i];
    }
    if (!finite) {
      return absl::InternalError(absl::StrFormat(
          "the MLP diverged in epoch %d (a logit not finite): lower the learning rate", epoch));
    }
    e.validation_logloss = loss / static_cast<double>(nv);
    e.validation_auc = RocAuc(vscores, validation_labels);
    e.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    fit.epochs.push_back(e);
    if (e.validation_logloss < best_loss) {
      best_loss = e.validation_logloss;
      best = mlp.params;
      fit.best_epoch = epoch;
    }
    if (on_epoch) on_epoch(epoch, e);
  }
  mlp.params = best;
  return fit;
}

}  // namespace astroconv
