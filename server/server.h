// The whole server: gRPC (service, health, reflection, TLS, limits), the served bundle and its
// reloads, metrics, and graceful shutdown. main.cc adds flags, environment and signals; the
// tests run it in-process.
#ifndef ASTROCONV_SERVER_SERVER_H_
#define ASTROCONV_SERVER_SERVER_H_

#include <sys/stat.h>

#include <chrono>
#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "core/base/mutex.h"
#include "grpcpp/server.h"
#include "server/model_store.h"
#include "server/observability.h"
#include "server/service.h"

namespace astroconv::server {

struct ServerOptions {
  std::string models;  // bundle path
  std::string listen = "0.0.0.0:50051";
  int threads = 0;                // evaluator threads (0: all cores)
  std::string metrics_listen;     // empty: no /metrics endpoint
  std::string tls_cert, tls_key;  // PEM files; both or neither
  std::string tls_client_ca;      // PEM; requires and verifies client certificates (mTLS)
  // Largest request (0: DefaultMessageLimit of the bundle loaded at start); responses may be
  // up to SendLimit of it.
  int max_message_bytes = 0;
  int max_candidates = 1024;      // RankAssignments
  int max_field_targets = 20000;  // OptimizeAssignment
  int max_queue = 256;            // calls waiting for an evaluator thread
  int query_threads = 2;          // cores one Predict may use when the others are idle
};

// The default request size limit: the largest legitimate request for `robots` robots and
// `max_candidates` candidates (MaxLegitimateRequestBytes) plus 4 KiB; 13.2 MB for 487 robots and
// 1024 candidates.
int DefaultMessageLimit(int robots, int max_candidates);
// The response size limit for a request limit: at least 4 MiB + 64 bytes a robot.
int SendLimit(int receive_limit, int robots);

class ConvergenceServer {
 public:
  // Loads the bundle, binds, and starts serving (health SERVING). Errors: the bundle's load
  // error; INVALID_ARGUMENT for unreadable TLS files; UNAVAILABLE when the address cannot be bound.
  static absl::StatusOr<std::unique_ptr<ConvergenceServer>> Start(const ServerOptions& options);
  ~ConvergenceServer();

  int port() const { return port_; }
  const ServerOptions& options() const { return options_; }
  std::shared_ptr<const ServedModel> model() const { return store_.Get(); }
  Metrics& metrics() { return metrics_; }
  // A channel to this server that bypasses the network (tests).
  std::shared_ptr<grpc::Channel> InProcessChannel();

  // Loads the bundle file again beside the served one and swaps it in. On error the old bundle
  // keeps serving and the error is returned (and logged, and counted).
  absl::Status Reload(const std::string& reason);
  // Reloads when the bundle file's identity (inode, size, mtime) changed since the last load
  // attempt. Returns true when it tried.
  bool ReloadIfChanged();

  // Health NOT_SERVING, then stops accepting calls and lets in-flight ones finish for up to
  // `grace_seconds` (later ones are cancelled), then stops the evaluator threads. Idempotent.
  void Shutdown(double grace_seconds);

 private:
  explicit ConvergenceServer(ServerOptions options);
  struct FileId {
    dev_t dev = 0;
    ino_t ino = 0;
    off_t size = 0;
    long long mtime_ns = 0;
    bool operator==(const FileId&) const = default;
  };
  static FileId Identify(const std::string& path);
  // Returns when no call is in flight or queued, or at `deadline`.
  void WaitForCallsInFlight(std::chrono::system_clock::time_point deadline) const;

  ServerOptions options_;
  Metrics metrics_;
  ModelStore store_;
  std::unique_ptr<WorkerPool> pool_;
  std::unique_ptr<ConvergenceService> service_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  Mutex reload_mu_;  // one reload at a time
  FileId last_seen_ ABSL_GUARDED_BY(reload_mu_);
  bool shut_down_ = false;
};

}  // namespace astroconv::server

#endif  // ASTROCONV_SERVER_SERVER_H_
