#include "server/service.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <numeric>
#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"

namespace astroconv::server {
namespace {

// Per evaluator thread: the workspace and arrays of the model it last served (no allocation
// per request; rebuilt only after a reload).
struct Scratch {
  const ServedModel* model = nullptr;
  std::weak_ptr<const ServedModel> alive;
  std::unique_ptr<FastEvaluator::Workspace> workspace;
  std::vector<Vec2> targets;
  std::vector<Parity> parity;
  std::vector<double> decisions;
  std::vector<double> probabilities;
};

Scratch& ScratchFor(const std::shared_ptr<const ServedModel>& model, int batch) {
  thread_local Scratch s;
  if (s.model != model.get() || s.alive.expired() || s.workspace->max_batch() < batch) {
    s.model = model.get();
    s.alive = model;
    s.workspace = model->evaluator->NewWorkspace(batch);
    const size_t n = static_cast<size_t>(model->rules.robots()) * static_cast<size_t>(batch);
    s.targets.assign(n, Vec2{});
    s.parity.assign(n, Parity::kClockwise);
    s.decisions.assign(n, 0.0);
    s.probabilities.assign(static_cast<size_t>(model->rules.robots()), 0.0);
  }
  return s;
}

grpc::Status CheckAlive(grpc::CallbackServerContext* context) {
  if (context->IsCancelled()) return grpc::Status(grpc::StatusCode::CANCELLED, "the call was cancelled");
  if (context->deadline() < std::chrono::system_clock::now()) {
    return grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED, "the call's deadline passed before it was answered");
  }
  return grpc::Status::OK;
}

grpc::Status NoModel() { return grpc::Status(grpc::StatusCode::UNAVAILABLE, "no bundle is loaded"); }

struct Score {
  double rate = 0.0;
  int converging = 0;
};

// The swarm rate (mean probability) and converging count; each robot's probability also goes to
// `probabilities` when given.
Score Summarize(const ServedModel& m, const double* decisions, double* probabilities = nullptr) {
  Score s;
  const int n = m.rules.robots();
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double p = m.evaluator->Probability(i, decisions[i]);
    if (probabilities != nullptr) probabilities[i] = p;
    sum += p;
    if (decisions[i] > 0.0) ++s.converging;
  }
  s.rate = sum / n;
  return s;
}

}  // namespace

std::string StatusCodeName(grpc::StatusCode code) {
  // gRPC's codes are the canonical codes absl::StatusCode numbers the same way.
  const std::string name = absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
  return name.empty() ? "UNKNOWN" : name;
}

WorkerPool::WorkerPool(int threads, int max_queue) : max_queue_(static_cast<size_t>(std::max(1, max_queue))) {
  for (int i = 0; i < std::max(1, threads); ++i) threads_.emplace_back([this] { Run(); });
}

WorkerPool::~WorkerPool() { Stop(); }

bool WorkerPool::TrySubmit(std::function<void()> task) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_ || queue_.size() >= max_queue_) return false;
    queue_.push_back(std::move(task));
    busy_.fetch_add(1, std::memory_order_relaxed);
  }
  cv_.notify_one();
  return true;
}

void WorkerPool::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_ && threads_.empty()) return;
    stopping_ = true;
  }
  cv_.notify_all();
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
}

void WorkerPool::Run() {
  for (;;) {
    std::function<void()> task;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping, and everything queued has run
      task = std::move(queue_.front());
      queue_.pop_front();
    }
    task();
    busy_.fetch_sub(1, std::memory_order_relaxed);
  }
}

ConvergenceService::ConvergenceService(ModelStore& store, WorkerPool& pool, Metrics* metrics, ServiceOptions options)
    : store_(store), pool_(pool), metrics_(metrics), options_(options) {}

grpc::ServerUnaryReactor* ConvergenceService::Dispatch(grpc::CallbackServerContext* context, const char* method,
                                                       std::function<grpc::Status()> work) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  const auto start = std::chrono::steady_clock::now();
  auto finish = [this, reactor, method, start](const grpc::Status& status) {
    if (metrics_ != nullptr) {
      metrics_->RecordRequest(method, StatusCodeName(status.error_code()),
                              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    reactor->Finish(status);
  };
  if (!pool_.TrySubmit([work = std::move(work), finish] { finish(work()); })) {
    finish(grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED, "server busy: the request queue is full; retry with backoff"));
  }
  return reactor;
}

grpc::ServerUnaryReactor* ConvergenceService::Predict(grpc::CallbackServerContext* context,
                                                      const v1::PredictRequest* request, v1::PredictResponse* response) {
  return Dispatch(context, "Predict", [this, context, request, response] { return DoPredict(context, *request, *response); });
}

grpc::ServerUnaryReactor* ConvergenceService::RankAssignments(grpc::CallbackServerContext* context,
                                                              const v1::RankRequest* request, v1::RankResponse* response) {
  return Dispatch(context, "RankAssignments", [this, context, request, response] { return DoRank(context, *request, *response); });
}

grpc::ServerUnaryReactor* ConvergenceService::GetModelInfo(grpc::CallbackServerContext* context,
                                                           const v1::ModelInfoRequest* /*request*/, v1::ModelInfo* response) {
  // No evaluation: answered on gRPC's thread.
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  const auto start = std::chrono::steady_clock::now();
  const std::shared_ptr<const ServedModel> model = store_.Get();
  grpc::Status status = NoModel();
  if (model) {
    *response = ModelInfoOf(*model);
    status = grpc::Status::OK;
  }
  if (metrics_ != nullptr) {
    metrics_->RecordRequest("GetModelInfo", StatusCodeName(status.error_code()),
                            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  reactor->Finish(status);
  return reactor;
}

grpc::Status ConvergenceService::DoPredict(grpc::CallbackServerContext* context, const v1::PredictRequest& request,
                                           v1::PredictResponse& response) {
  if (grpc::Status s = CheckAlive(context); !s.ok()) return s;
  const std::shared_ptr<const ServedModel> model = store_.Get();
  if (!model) return NoModel();
  if (!request.has_assignment()) return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "assignment: missing");
  if (grpc::Status s = ValidateThreshold(request.has_min_convergence_rate(), request.min_convergence_rate()); !s.ok()) return s;
  Scratch& s = ScratchFor(model, options_.rank_batch);
  if (grpc::Status v = ToTargets(request.assignment(), model->rules, "assignment", s.targets.data(), s.parity.data()); !v.ok()) {
    return v;
  }
  s.workspace->set_threads(QueryThreads());
  model->evaluator->Evaluate(s.targets.data(), s.parity.data(), 1, *s.workspace, s.decisions.data());
  const int n = model->rules.robots();
  const Score score = Summarize(*model, s.decisions.data(), s.probabilities.data());
  if (!request.omit_robots()) {
    response.mutable_robots()->Reserve(n);
    for (int i = 0; i < n; ++i) {
      v1::RobotPrediction* p = response.add_robots();
      const double f = s.decisions[static_cast<size_t>(i)];
      p->set_robot_id(i);
      p->set_converges(f > 0.0);
      p->set_decision_value(f);
      p->set_probability(s.probabilities[static_cast<size_t>(i)]);
    }
  }
  response.set_predicted_convergence_rate(score.rate);
  response.set_predicted_converging(score.converging);
  response.set_robots_total(n);
  if (request.has_min_convergence_rate()) response.set_meets_threshold(score.rate >= request.min_convergence_rate());
  *response.mutable_bundle() = model->ref;
  response.set_label(request.assignment().label());
  return grpc::Status::OK;
}

grpc::Status ConvergenceService::DoRank(grpc::CallbackServerContext* context, const v1::RankRequest& request,
                                        v1::RankResponse& response) {
  if (grpc::Status s = CheckAlive(context); !s.ok()) return s;
  const std::shared_ptr<const ServedModel> model = store_.Get();
  if (!model) return NoModel();
  if (grpc::Status s = ValidateRank(request, model->rules); !s.ok()) return s;
  const int batch = options_.rank_batch;
  Scratch& s = ScratchFor(model, batch);
  const int n = model->rules.robots();
  const int k = request.candidates_size();
  std::vector<Score> scores(static_cast<size_t>(k));
  for (int c0 = 0; c0 < k; c0 += batch) {
    if (c0 > 0) {
      if (grpc::Status alive = CheckAlive(context); !alive.ok()) return alive;
    }
    const int count = std::min(batch, k - c0);
    for (int c = 0; c < count; ++c) {
      const size_t off = static_cast<size_t>(c) * static_cast<size_t>(n);
      if (grpc::Status v = ToTargets(request.candidates(c0 + c), model->rules, absl::StrFormat("candidates[%d]", c0 + c),
                                     &s.targets[off], &s.parity[off]);
          !v.ok()) {
        return v;
      }
    }
    s.workspace->set_threads(QueryThreads());
    model->evaluator->Evaluate(s.targets.data(), s.parity.data(), count, *s.workspace, s.decisions.data());
    for (int c = 0; c < count; ++c) {
      scores[static_cast<size_t>(c0 + c)] = Summarize(*model, &s.decisions[static_cast<size_t>(c) * static_cast<size_t>(n)]);
    }
  }
  std::vector<int> order(static_cast<size_t>(k));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const Score& x = scores[static_cast<size_t>(a)];
    const Score& y = scores[static_cast<size_t>(b)];
    if (x.rate != y.rate) return x.rate > y.rate;
    return x.converging > y.converging;
  });
  const int keep = request.top_k() > 0 ? std::min(request.top_k(), k) : k;
  for (int r = 0; r < keep; ++r) {
    const int idx = order[static_cast<size_t>(r)];
    v1::RankedAssignment* out = response.add_ranked();
    out->set_index(idx);
    out->set_label(request.candidates(idx).label());
    out->set_predicted_convergence_rate(scores[static_cast<size_t>(idx)].rate);
    out->set_predicted_converging(scores[static_cast<size_t>(idx)].converging);
    if (request.has_min_convergence_rate()) {
      out->set_meets_threshold(scores[static_cast<size_t>(idx)].rate >= request.min_convergence_rate());
    }
  }
  response.set_candidates(k);
  *response.mutable_bundle() = model->ref;
  return grpc::Status::OK;
}

}  // namespace astroconv::server
