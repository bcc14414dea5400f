// astroconv.v1.ConvergencePredictor over the callback API. gRPC's threads only validate the
// call's shape and hand it to a bounded pool of evaluator threads (the work is ~1-3 ms of CPU per
// assignment); a full queue answers RESOURCE_EXHAUSTED at once instead of piling up latency.
// Deadlines are checked when a call leaves the queue (an expired call is not parsed or evaluated),
// between RankAssignments batches and when the answer is given.
#ifndef ASTROCONV_SERVER_SERVICE_H_
#define ASTROCONV_SERVER_SERVICE_H_

#include <atomic>
#include <deque>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "astroconv/v1/convergence.grpc.pb.h"
#include "core/base/mutex.h"
#include "server/model_store.h"
#include "server/observability.h"

namespace astroconv::server {

// A fixed set of threads and a bounded FIFO queue.
class WorkerPool {
 public:
  WorkerPool(int threads, int max_queue);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // False when the queue is full or the pool is stopping.
  bool TrySubmit(std::function<void()> task);
  // Runs what is queued, then joins the threads.
  void Stop();
  int threads() const { return static_cast<int>(threads_.size()); }
  // Tasks queued or running (a task that asks counts itself).
  int busy() const { return busy_.load(std::memory_order_relaxed); }

 private:
  void Run();

  const size_t max_queue_;
  Mutex mu_;
  CondVar cv_;
  std::deque<std::function<void()>> queue_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::atomic<int> busy_{0};
  std::vector<std::thread> threads_;
};

struct ServiceOptions {
  // RankAssignments evaluates candidates in batches of this many (one pass over the data each).
  int rank_batch = 16;
};

// The generated service with every method taking the raw request bytes: gRPC 1.51's callback
// handler answers a request body that does not parse with UNIMPLEMENTED and an empty message, so
// the service parses the bytes itself and answers INVALID_ARGUMENT naming the request type.
using RawConvergenceService = v1::ConvergencePredictor::WithRawCallbackMethod_Predict<
    v1::ConvergencePredictor::WithRawCallbackMethod_RankAssignments<
        v1::ConvergencePredictor::WithRawCallbackMethod_GetModelInfo<
            v1::ConvergencePredictor::WithRawCallbackMethod_OptimizeAssignment<
                v1::ConvergencePredictor::Service>>>>;

class ConvergenceService final : public RawConvergenceService {
 public:
  ConvergenceService(ModelStore& store, WorkerPool& pool, Metrics* metrics,
                     ServiceOptions options = {});

  grpc::ServerUnaryReactor* Predict(grpc::CallbackServerContext* context,
                                    const grpc::ByteBuffer* request,
                                    grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* RankAssignments(grpc::CallbackServerContext* context,
                                            const grpc::ByteBuffer* request,
                                            grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetModelInfo(grpc::CallbackServerContext* context,
                                         const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* OptimizeAssignment(grpc::CallbackServerContext* context,
                                               const grpc::ByteBuffer* request,
                                               grpc::ByteBuffer* response) override;

  // Calls taken and not yet done (their response sent, or the call cancelled).
  int in_flight() const { return in_flight_.load(); }

 private:
  class Call;
  template <class Request, class Response>
  grpc::Status Handle(grpc::CallbackServerContext* context, const char* method,
                      const grpc::ByteBuffer& request_bytes, grpc::ByteBuffer& response_bytes,
                      grpc::Status (ConvergenceService::*run)(grpc::CallbackServerContext*,
                                                              const Request&, Response&));

  grpc::Status DoPredict(grpc::CallbackServerContext* context, const v1::PredictRequest& request,
                         v1::PredictResponse& response);
  grpc::Status DoRank(grpc::CallbackServerContext* context, const v1::RankRequest& request,
                      v1::RankResponse& response);
  grpc::Status DoOptimize(grpc::CallbackServerContext* context, const v1::OptimizeRequest& request,
                          v1::OptimizeResponse& response);
  grpc::Status DoModelInfo(grpc::CallbackServerContext* context,
                           const v1::ModelInfoRequest& request, v1::ModelInfo& response);
  // The cores an evaluation may use now: all of its evaluator's while this is the pool's only
  // task, else 1 (each busy worker keeps its own core; no helper threads competing with them).
  int QueryThreads() const { return pool_.busy() <= 1 ? 1 << 20 : 1; }
  // Queues `work` on the pool (or runs it here when `inline_work`); answers the call with its
  // status and records in the metrics the status the caller gets.
  grpc::ServerUnaryReactor* Dispatch(grpc::CallbackServerContext* context, const char* method,
                                     bool inline_work, std::function<grpc::Status()> work);

  // Logs a request refused before validation (a body that does not parse), rate-limited.
  void LogRefusal(const char* method, const grpc::Status& status, const std::string& peer);

  ModelStore& store_;
  WorkerPool& pool_;
  Metrics* metrics_;
  ServiceOptions options_;
  std::atomic<int> in_flight_{0};
  Mutex refusal_mu_;
  long long refusal_second_ ABSL_GUARDED_BY(refusal_mu_) = 0;
  int refusals_this_second_ ABSL_GUARDED_BY(refusal_mu_) = 0;
  long long refusals_suppressed_ ABSL_GUARDED_BY(refusal_mu_) = 0;
};

// "OK", "INVALID_ARGUMENT", ... (metric labels and logs).
std::string StatusCodeName(grpc::StatusCode code);

}  // namespace astroconv::server

#endif  // ASTROCONV_SERVER_SERVICE_H_
