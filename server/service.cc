#include "server/service.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <numeric>
#include <optional>
#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "core/plan/baseline_planner.h"
#include "core/plan/optimizer.h"
#include "google/protobuf/stubs/logging.h"
#include "grpcpp/support/proto_buffer_reader.h"
#include "proto/parity.h"
#include "spdlog/spdlog.h"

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
  std::vector<std::uint8_t> offline;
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
    s.offline.assign(static_cast<size_t>(model->rules.robots()), 0);
  }
  return s;
}

// A call whose deadline passed, or that its caller cancelled, gets that status whatever was
// computed for it: it is what the caller sees, and so what the metrics count.
grpc::Status CheckAlive(grpc::CallbackServerContext* context) {
  if (context->deadline() <= std::chrono::system_clock::now()) {
    return grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED,
                        "the call's deadline passed before it was answered");
  }
  if (context->IsCancelled())
    return grpc::Status(grpc::StatusCode::CANCELLED, "the call was cancelled");
  return grpc::Status::OK;
}

// libprotobuf reports some parse errors (a string field that is not UTF-8) through its log.
// While a request is parsed on this thread, they go to the request's error message; any other
// libprotobuf message goes to the server's log in its format instead of a raw line on stderr.
thread_local std::string* t_parse_errors = nullptr;

void ProtobufLog(google::protobuf::LogLevel level, const char* file, int line,
                 const std::string& message) {
  if (t_parse_errors != nullptr) {
    if (!t_parse_errors->empty()) *t_parse_errors += "; ";
    *t_parse_errors += message;
    return;
  }
  Log(level >= google::protobuf::LOGLEVEL_ERROR ? spdlog::level::err : spdlog::level::warn,
      "libprotobuf: " + message, {{"source", absl::StrFormat("%s:%d", file, line)}});
}

// Parses a raw request body. A body that is not a valid encoding of the request type gets
// INVALID_ARGUMENT naming the type and, where libprotobuf says, the field.
template <class Message>
grpc::Status ParseRequest(const grpc::ByteBuffer& bytes, Message& message) {
  grpc::ByteBuffer copy(bytes);  // the reader needs a mutable buffer; this shares the slices
  grpc::ProtoBufferReader reader(&copy);
  std::string errors;
  t_parse_errors = &errors;
  const bool parsed = message.ParseFromZeroCopyStream(&reader) && reader.status().ok();
  t_parse_errors = nullptr;
  if (parsed) return grpc::Status::OK;
  return grpc::Status(
      grpc::StatusCode::INVALID_ARGUMENT,
      absl::StrFormat("could not parse the request as %s: %s", Message::descriptor()->full_name(),
                      errors.empty() ? "not a valid protocol buffer encoding of it" : errors));
}

grpc::Status NoModel() {
  return grpc::Status(grpc::StatusCode::UNAVAILABLE, "no bundle is loaded");
}

struct Score {
  double rate = 0.0;
  int converging = 0;
  int moving = 0;
};

// The swarm's score: the mean calibrated probability and the count of converging robots, over
// the robots that move (`offline`, when given, marks those that do not); each robot's
// probability also goes to `probabilities` when given.
Score Summarize(const ServedModel& m, const double* decisions, double* probabilities = nullptr,
                const std::uint8_t* offline = nullptr) {
  Score s;
  const int n = m.rules.robots();
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double p = m.evaluator->Probability(i, decisions[i]);
    if (probabilities != nullptr) probabilities[i] = p;
    if (offline != nullptr && offline[i]) continue;
    sum += p;
    ++s.moving;
    if (decisions[i] > 0.0) ++s.converging;
  }
  s.rate = s.moving > 0 ? sum / s.moving : 0.0;
  return s;
}

}  // namespace

std::string StatusCodeName(grpc::StatusCode code) {
  // gRPC's codes are the canonical codes absl::StatusCode numbers the same way.
  const std::string name = absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
  return name.empty() ? "UNKNOWN" : name;
}

WorkerPool::WorkerPool(int threads, int max_queue)
    : max_queue_(static_cast<size_t>(std::max(1, max_queue))) {
  for (int i = 0; i < std::max(1, threads); ++i) threads_.emplace_back([this] { Run(); });
}

WorkerPool::~WorkerPool() { Stop(); }

bool WorkerPool::TrySubmit(std::function<void()> task) {
  {
    MutexLock lock(&mu_);
    if (stopping_ || queue_.size() >= max_queue_) return false;
    queue_.push_back(std::move(task));
    busy_.fetch_add(1, std::memory_order_relaxed);
  }
  cv_.Signal();
  return true;
}

void WorkerPool::Stop() {
  {
    MutexLock lock(&mu_);
    if (stopping_ && threads_.empty()) return;
    stopping_ = true;
  }
  cv_.SignalAll();
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
}

void WorkerPool::Run() {
  for (;;) {
    std::function<void()> task;
    {
      MutexLock lock(&mu_);
      while (!stopping_ && queue_.empty()) cv_.Wait(&mu_);
      if (queue_.empty()) return;  // stopping, and everything queued has run
      task = std::move(queue_.front());
      queue_.pop_front();
    }
    task();
    busy_.fetch_sub(1, std::memory_order_relaxed);
  }
}

// One call: answered once, counted in flight until gRPC is done with it (its status sent, or
// the call cancelled), so that shutdown knows when none is left. The metrics count the status
// the caller got: one that gRPC could not deliver (the caller's deadline passed, or it
// cancelled) counts as DEADLINE_EXCEEDED or CANCELLED, whatever was computed.
// gRPC runs OnDone only after the method handler has returned the reactor, so Answer may finish
// the call before Dispatch returns it.
class ConvergenceService::Call final : public grpc::ServerUnaryReactor {
 public:
  Call(ConvergenceService& service, grpc::CallbackServerContext* context, const char* method)
      : service_(service),
        context_(context),
        method_(method),
        start_(std::chrono::steady_clock::now()) {
    service_.in_flight_.fetch_add(1);
  }

  void Answer(const grpc::Status& computed) {
    const grpc::Status alive = CheckAlive(context_);
    code_ = alive.ok() ? computed.error_code() : alive.error_code();
    Finish(alive.ok() ? computed : alive);
  }

  void OnDone() override {
    if (context_->IsCancelled()) {  // the status was not delivered
      code_ = context_->deadline() <= std::chrono::system_clock::now()
                  ? grpc::StatusCode::DEADLINE_EXCEEDED
                  : grpc::StatusCode::CANCELLED;
    }
    if (service_.metrics_ != nullptr) {
      service_.metrics_->RecordRequest(
          method_, StatusCodeName(code_),
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count());
    }
    service_.in_flight_.fetch_sub(1);
    delete this;
  }

 private:
  ConvergenceService& service_;
  grpc::CallbackServerContext* context_;
  const char* method_;
  std::chrono::steady_clock::time_point start_;
  grpc::StatusCode code_ = grpc::StatusCode::OK;
};

ConvergenceService::ConvergenceService(ModelStore& store, WorkerPool& pool, Metrics* metrics,
                                       ServiceOptions options)
    : store_(store), pool_(pool), metrics_(metrics), options_(options) {
  static std::once_flag once;
  std::call_once(once, [] { google::protobuf::SetLogHandler(&ProtobufLog); });
}

grpc::ServerUnaryReactor* ConvergenceService::Dispatch(grpc::CallbackServerContext* context,
                                                       const char* method, bool inline_work,
                                                       std::function<grpc::Status()> work) {
  Call* call = new Call(*this, context, method);
  if (inline_work) {
    call->Answer(work());
  } else if (!pool_.TrySubmit([work = std::move(work), call] { call->Answer(work()); })) {
    call->Answer(grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                              "server busy: the request queue is full; retry with backoff"));
  }
  return call;
}

void ConvergenceService::LogRefusal(const char* method, const grpc::Status& status,
                                    const std::string& peer) {
  // At most kRefusalsLoggedPerSecond lines a second: a client that sends garbage in a loop must
  // not flood the log. The next line logged says how many were left out.
  constexpr int kRefusalsLoggedPerSecond = 10;
  const long long second = std::chrono::duration_cast<std::chrono::seconds>(
                               std::chrono::steady_clock::now().time_since_epoch())
                               .count();
  long long suppressed = 0;
  {
    MutexLock lock(&refusal_mu_);
    if (second != refusal_second_) {
      refusal_second_ = second;
      refusals_this_second_ = 0;
    }
    if (++refusals_this_second_ > kRefusalsLoggedPerSecond) {
      ++refusals_suppressed_;
      return;
    }
    suppressed = refusals_suppressed_;
    refusals_suppressed_ = 0;
  }
  LogWarn("request refused", {{"method", method},
                              {"code", StatusCodeName(status.error_code())},
                              {"error", status.error_message()},
                              {"peer", peer},
                              {"refusals_not_logged_before", std::to_string(suppressed)}});
}

template <class Request, class Response>
grpc::Status ConvergenceService::Handle(
    grpc::CallbackServerContext* context, const char* method, const grpc::ByteBuffer& request_bytes,
    grpc::ByteBuffer& response_bytes,
    grpc::Status (ConvergenceService::*run)(grpc::CallbackServerContext*, const Request&,
                                            Response&)) {
  // A call that expired or was cancelled while it waited is not parsed or evaluated.
  if (grpc::Status s = CheckAlive(context); !s.ok()) return s;
  Request request;
  if (grpc::Status s = ParseRequest(request_bytes, request); !s.ok()) {
    LogRefusal(method, s, context->peer());
    return s;
  }
  Response response;
  if (grpc::Status s = (this->*run)(context, request, response); !s.ok()) return s;
  bool own_buffer = false;
  return grpc::SerializationTraits<Response>::Serialize(response, &response_bytes, &own_buffer);
}

grpc::ServerUnaryReactor* ConvergenceService::Predict(grpc::CallbackServerContext* context,
                                                      const grpc::ByteBuffer* request,
                                                      grpc::ByteBuffer* response) {
  return Dispatch(context, "Predict", false, [this, context, request, response] {
    return Handle(context, "Predict", *request, *response, &ConvergenceService::DoPredict);
  });
}

grpc::ServerUnaryReactor* ConvergenceService::RankAssignments(grpc::CallbackServerContext* context,
                                                              const grpc::ByteBuffer* request,
                                                              grpc::ByteBuffer* response) {
  return Dispatch(context, "RankAssignments", false, [this, context, request, response] {
    return Handle(context, "RankAssignments", *request, *response, &ConvergenceService::DoRank);
  });
}

grpc::ServerUnaryReactor* ConvergenceService::GetModelInfo(grpc::CallbackServerContext* context,
                                                           const grpc::ByteBuffer* request,
                                                           grpc::ByteBuffer* response) {
  // No evaluation: answered on gRPC's thread.
  return Dispatch(context, "GetModelInfo", true, [this, context, request, response] {
    return Handle(context, "GetModelInfo", *request, *response, &ConvergenceService::DoModelInfo);
  });
}

grpc::ServerUnaryReactor* ConvergenceService::OptimizeAssignment(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
    grpc::ByteBuffer* response) {
  return Dispatch(context, "OptimizeAssignment", false, [this, context, request, response] {
    return Handle(context, "OptimizeAssignment", *request, *response,
                  &ConvergenceService::DoOptimize);
  });
}

namespace {

void ToProto(const PlannedAssignment& a, const Field& field, v1::PlannedAssignment* out) {
  out->mutable_robots()->Reserve(a.robots());
  for (int i = 0; i < a.robots(); ++i) {
    const size_t k = static_cast<size_t>(i);
    v1::PlannedRobot* r = out->add_robots();
    r->set_robot_id(i);
    r->set_x_mm(a.position[k].x);
    r->set_y_mm(a.position[k].y);
    r->set_parity(ToProtoParity(a.parity[k]));
    if (a.target[k] != kSky) r->set_target_id(field.targets()[static_cast<size_t>(a.target[k])].id);
  }
}

}  // namespace

grpc::Status ConvergenceService::DoOptimize(grpc::CallbackServerContext* /*context*/,
                                            const v1::OptimizeRequest& request,
                                            v1::OptimizeResponse& response) {
  const std::shared_ptr<const ServedModel> model = store_.Get();
  if (!model) return NoModel();
  if (grpc::Status s = ValidateOptimize(request, model->rules); !s.ok()) return s;
  if (!model->geometry) {
    return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                        "OptimizeAssignment needs the layout's fiducials: " + model->plane_error);
  }
  std::optional<Field> field;
  if (grpc::Status s = ToField(request, model->rules, *model->plane, &field); !s.ok()) return s;
  const PlanGeometry& geometry = *model->geometry;
  const bool free_parity = model->rules.scenario == Scenario::kGeneralized;
  PlannedAssignment initial;
  if (request.has_initial()) {
    if (grpc::Status s = ToPlanned(request.initial(), model->rules, *field, geometry, &initial);
        !s.ok())
      return s;
  } else {
    BaselineOptions bo;
    bo.seed = request.seed();
    bo.parity = model->rules.constrained_parity;
    bo.free_parity = free_parity;
    bo.time_limit_s = 5.0;
    auto base = PlanBaseline(*field, geometry, bo);
    if (!base.ok()) {
      return grpc::Status(grpc::StatusCode::INTERNAL,
                          "the baseline planner failed: " + std::string(base.status().message()));
    }
    response.set_baseline_ms(1e3 * base->solve_s);
    initial = std::move(base->assignment);
  }
  const AssignmentOptimizer optimizer(*model->evaluator, *field, geometry, free_parity);
  PlannedAssignment result;
  if (request.mode() == v1::OPTIMIZE_MODE_REPAIR) {
    const std::vector<int> dead(request.deadlocked_robots().begin(),
                                request.deadlocked_robots().end());
    auto r = optimizer.Repair(initial, dead, std::max(1, request.repair_changes()), request.seed());
    if (!r.ok())
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, std::string(r.status().message()));
    response.set_objective_before(r->objective_before);
    response.set_objective_after(r->objective_after);
    for (const RepairChange& c : r->changes) {
      v1::RepairChange* out = response.add_changes();
      out->set_robot_id(c.robot);
      out->set_give_up(c.give_up);
      if (!c.give_up) out->set_target_id(field->targets()[static_cast<size_t>(c.new_target)].id);
    }
    result = std::move(r->assignment);
  } else {
    OptimizerOptions oo;
    oo.mode = request.mode() == v1::OPTIMIZE_MODE_TRADE ? OptimizeMode::kTrade
                                                        : OptimizeMode::kKeepCounts;
    oo.seed = request.seed();
    oo.budget_ms = request.budget_ms();
    oo.max_moves = static_cast<long long>(std::min<std::uint64_t>(request.max_moves(), 1ull << 40));
    auto r = optimizer.Optimize(initial, oo);
    if (!r.ok())
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, std::string(r.status().message()));
    response.set_objective_before(r->objective_before);
    response.set_objective_after(r->objective_after);
    response.set_moves_tried(r->moves_tried);
    response.set_moves_accepted(r->moves_accepted);
    response.set_elapsed_ms(r->elapsed_ms);
    result = std::move(r->assignment);
  }
  ToProto(result, *field, response.mutable_assignment());
  response.set_skipped_targets(field->skipped());
  for (int c : CountPerPriority(initial, *field)) response.add_per_priority_before(c);
  for (int c : CountPerPriority(result, *field)) response.add_per_priority_after(c);
  *response.mutable_bundle() = model->ref;
  return grpc::Status::OK;
}

grpc::Status ConvergenceService::DoModelInfo(grpc::CallbackServerContext* /*context*/,
                                             const v1::ModelInfoRequest& /*request*/,
                                             v1::ModelInfo& response) {
  const std::shared_ptr<const ServedModel> model = store_.Get();
  if (!model) return NoModel();
  response = ModelInfoOf(*model);
  return grpc::Status::OK;
}

grpc::Status ConvergenceService::DoPredict(grpc::CallbackServerContext* /*context*/,
                                           const v1::PredictRequest& request,
                                           v1::PredictResponse& response) {
  const std::shared_ptr<const ServedModel> model = store_.Get();
  if (!model) return NoModel();
  if (request.has_assignment() == request.has_configuration()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        request.has_assignment() ? "give an assignment or a configuration, not both"
                                                 : "assignment: missing (or give a configuration)");
  }
  if (grpc::Status s =
          ValidateThreshold(request.has_min_convergence_rate(), request.min_convergence_rate());
      !s.ok())
    return s;
  v1::Assignment converted;
  if (request.has_configuration()) {
    if (grpc::Status v =
            ConfigurationToAssignment(request.configuration(), model->rules, &converted);
        !v.ok())
      return v;
  }
  const v1::Assignment& assignment = request.has_configuration() ? converted : request.assignment();
  Scratch& s = ScratchFor(model, options_.rank_batch);
  if (grpc::Status v = ToTargets(assignment, model->rules,
                                 request.has_configuration() ? "configuration" : "assignment",
                                 s.targets.data(), s.parity.data(), s.offline.data());
      !v.ok()) {
    return v;
  }
  s.workspace->set_threads(QueryThreads());
  model->evaluator->Evaluate(s.targets.data(), s.parity.data(), 1, *s.workspace,
                             s.decisions.data());
  const int n = model->rules.robots();
  const Score score =
      Summarize(*model, s.decisions.data(), s.probabilities.data(), s.offline.data());
  if (!request.omit_robots()) {
    const LayoutNames& names = model->bundle->names();
    response.mutable_robots()->Reserve(n);
    for (int i = 0; i < n; ++i) {
      const size_t k = static_cast<size_t>(i);
      v1::RobotPrediction* p = response.add_robots();
      const double f = s.decisions[k];
      p->set_robot_id(i);
      p->set_converges(f > 0.0);
      p->set_decision_value(f);
      p->set_probability(s.probabilities[k]);
      if (names.named()) {
        p->set_positioner_id(names.positioner_ids[k]);
        p->set_hole_id(names.hole_ids[k]);
      }
      p->set_offline(s.offline[k] != 0);
      p->set_x_mm(s.targets[k].x);
      p->set_y_mm(s.targets[k].y);
      p->set_parity(ToProtoParity(s.parity[k]));
    }
  }
  response.set_predicted_convergence_rate(score.rate);
  response.set_predicted_converging(score.converging);
  response.set_robots_total(score.moving);
  if (request.has_min_convergence_rate())
    response.set_meets_threshold(score.rate >= request.min_convergence_rate());
  *response.mutable_bundle() = model->ref;
  response.set_label(assignment.label());
  return grpc::Status::OK;
}

grpc::Status ConvergenceService::DoRank(grpc::CallbackServerContext* context,
                                        const v1::RankRequest& request,
                                        v1::RankResponse& response) {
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
      if (grpc::Status v =
              ToTargets(request.candidates(c0 + c), model->rules,
                        absl::StrFormat("candidates[%d]", c0 + c), &s.targets[off], &s.parity[off]);
          !v.ok()) {
        return v;
      }
    }
    s.workspace->set_threads(QueryThreads());
    model->evaluator->Evaluate(s.targets.data(), s.parity.data(), count, *s.workspace,
                               s.decisions.data());
    for (int c = 0; c < count; ++c) {
      scores[static_cast<size_t>(c0 + c)] =
          Summarize(*model, &s.decisions[static_cast<size_t>(c) * static_cast<size_t>(n)]);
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
      out->set_meets_threshold(scores[static_cast<size_t>(idx)].rate >=
                               request.min_convergence_rate());
    }
  }
  response.set_candidates(k);
  *response.mutable_bundle() = model->ref;
  return grpc::Status::OK;
}

}  // namespace astroconv::server
