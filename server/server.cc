#include "server/server.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <limits>
#include <sstream>
#include <thread>

#include "absl/strings/str_format.h"
#include "grpc/grpc.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "grpcpp/security/server_credentials.h"
#include "server/validation.h"

namespace astroconv::server {
namespace {

constexpr char kServiceName[] = "astroconv.v1.ConvergencePredictor";

absl::StatusOr<std::string> ReadFile(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::InvalidArgumentError(absl::StrFormat("%s %s: cannot read", what, path));
  std::stringstream ss;
  ss << in.rdbuf();
  if (ss.str().empty())
    return absl::InvalidArgumentError(absl::StrFormat("%s %s: empty", what, path));
  return ss.str();
}

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> Credentials(const ServerOptions& o) {
  if (o.tls_cert.empty() != o.tls_key.empty()) {
    return absl::InvalidArgumentError("--tls-cert and --tls-key go together");
  }
  if (o.tls_cert.empty()) {
    if (!o.tls_client_ca.empty())
      return absl::InvalidArgumentError("--tls-client-ca needs --tls-cert and --tls-key");
    return grpc::InsecureServerCredentials();
  }
  auto cert = ReadFile(o.tls_cert, "--tls-cert");
  if (!cert.ok()) return cert.status();
  auto key = ReadFile(o.tls_key, "--tls-key");
  if (!key.ok()) return key.status();
  grpc::SslServerCredentialsOptions ssl;
  ssl.pem_key_cert_pairs.push_back({*key, *cert});
  if (!o.tls_client_ca.empty()) {
    auto ca = ReadFile(o.tls_client_ca, "--tls-client-ca");
    if (!ca.ok()) return ca.status();
    ssl.pem_root_certs = *ca;
    ssl.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(ssl);
}

}  // namespace

int DefaultMessageLimit(int robots, int max_candidates) {
  // The largest legitimate request and a little room (a gRPC frame's own bytes are not counted
  // in the limit, but round up anyway); at most what gRPC's int limit holds.
  const long long limit = MaxLegitimateRequestBytes(robots, max_candidates) + 4096;
  return static_cast<int>(std::min<long long>(limit, std::numeric_limits<int>::max()));
}

int SendLimit(int receive_limit, int robots) {
  // Responses are the server's own: a Predict answer is ~26 bytes a robot, GetModelInfo ~40,
  // RankAssignments ~300 a candidate; never below the request limit.
  const long long floor = (4LL << 20) + 64LL * robots;
  return static_cast<int>(std::min<long long>(std::max<long long>(receive_limit, floor),
                                              std::numeric_limits<int>::max()));
}

ConvergenceServer::ConvergenceServer(ServerOptions options) : options_(std::move(options)) {}

ConvergenceServer::~ConvergenceServer() { Shutdown(0.0); }

ConvergenceServer::FileId ConvergenceServer::Identify(const std::string& path) {
  struct stat st {};
  FileId id;
  if (::stat(path.c_str(), &st) != 0) return id;
  id.dev = st.st_dev;
  id.ino = st.st_ino;
  id.size = st.st_size;
  id.mtime_ns = static_cast<long long>(st.st_mtim.tv_sec) * 1000000000LL + st.st_mtim.tv_nsec;
  return id;
}

absl::StatusOr<std::unique_ptr<ConvergenceServer>> ConvergenceServer::Start(
    const ServerOptions& options) {
  std::unique_ptr<ConvergenceServer> s(new ConvergenceServer(options));
  auto credentials = Credentials(options);
  if (!credentials.ok()) return credentials.status();
  {
    MutexLock lock(&s->reload_mu_);
    s->last_seen_ = Identify(options.models);
  }
  auto model = LoadServedModel(options.models, options.max_candidates, options.query_threads,
                               options.max_field_targets);
  if (!model.ok()) return model.status();
  s->store_.Set(*model);
  if (s->options_.max_message_bytes <= 0) {
    s->options_.max_message_bytes =
        DefaultMessageLimit((*model)->rules.robots(), options.max_candidates);
  }
  s->metrics_.SetBundle((*model)->ref.bundle_id(), options.models, (*model)->load_seconds);
  if (!options.metrics_listen.empty()) {
    if (auto st = s->metrics_.Expose(options.metrics_listen); !st.ok()) return st;
  }
  const int threads = options.threads > 0
                          ? options.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  s->pool_ = std::make_unique<WorkerPool>(threads, options.max_queue);
  s->service_ = std::make_unique<ConvergenceService>(s->store_, *s->pool_, &s->metrics_);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options.listen, *credentials, &s->port_);
  builder.RegisterService(s->service_.get());
  builder.SetMaxReceiveMessageSize(s->options_.max_message_bytes);
  builder.SetMaxSendMessageSize(SendLimit(s->options_.max_message_bytes, (*model)->rules.robots()));
  // Keepalive: ping idle connections every 60 s (drop them after 20 s without an answer), and
  // accept clients' pings no more often than every 10 s, with or without calls in flight.
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 60000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 20000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  s->server_ = builder.BuildAndStart();
  if (!s->server_ || s->port_ == 0) {
    return absl::UnavailableError(absl::StrFormat("cannot listen on %s", options.listen));
  }
  s->server_->GetHealthCheckService()->SetServingStatus(true);
  s->server_->GetHealthCheckService()->SetServingStatus(kServiceName, true);
  s->metrics_.SetServing(true);
  return s;
}

absl::Status ConvergenceServer::Reload(const std::string& reason) {
  MutexLock lock(&reload_mu_);
  last_seen_ = Identify(options_.models);
  auto model = LoadServedModel(options_.models, options_.max_candidates, options_.query_threads,
                               options_.max_field_targets);
  if (!model.ok()) {
    metrics_.RecordReload(false);
    LogError("reload refused; the old bundle keeps serving",
             {{"reason", reason},
              {"path", options_.models},
              {"error", std::string(model.status().message())},
              {"serving_bundle", store_.Get()->ref.bundle_id()}});
    return model.status();
  }
  const long long needed =
      MaxLegitimateRequestBytes((*model)->rules.robots(), options_.max_candidates);
  if (needed > options_.max_message_bytes) {
    LogWarn(
        "the new bundle's largest request exceeds the message limit set at start; restart to raise "
        "it",
        {{"largest_request_bytes", std::to_string(needed)},
         {"max_message_bytes", std::to_string(options_.max_message_bytes)}});
  }
  const std::string old_id = store_.Get()->ref.bundle_id();
  store_.Set(*model);
  metrics_.RecordReload(true);
  metrics_.SetBundle((*model)->ref.bundle_id(), options_.models, (*model)->load_seconds);
  LogInfo("bundle reloaded", {{"reason", reason},
                              {"path", options_.models},
                              {"old_bundle", old_id},
                              {"bundle", (*model)->ref.bundle_id()},
                              {"load_seconds", absl::StrFormat("%.3f", (*model)->load_seconds)}});
  return absl::OkStatus();
}

bool ConvergenceServer::ReloadIfChanged() {
  const FileId now = Identify(options_.models);
  {
    MutexLock lock(&reload_mu_);
    if (now == last_seen_ || now.ino == 0) return false;  // unchanged, or missing (keep serving)
  }
  (void)Reload("bundle file changed");
  return true;
}

std::shared_ptr<grpc::Channel> ConvergenceServer::InProcessChannel() {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(
      SendLimit(options_.max_message_bytes, store_.Get()->rules.robots()));
  args.SetMaxSendMessageSize(options_.max_message_bytes);
  return server_->InProcessChannel(args);
}

void ConvergenceServer::WaitForCallsInFlight(std::chrono::system_clock::time_point deadline) const {
  // A call gRPC has taken but not yet handed to the service is not counted: ask twice, 20 ms
  // apart, before calling the server idle.
  int idle_checks = 0;
  while (std::chrono::system_clock::now() < deadline) {
    const bool idle = service_->in_flight() == 0 && pool_->busy() == 0;
    idle_checks = idle ? idle_checks + 1 : 0;
    if (idle_checks >= 2) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(idle ? 20 : 5));
  }
}

void ConvergenceServer::Shutdown(double grace_seconds) {
  if (shut_down_) return;
  shut_down_ = true;
  metrics_.SetServing(false);
  if (server_) {
    server_->GetHealthCheckService()->SetServingStatus(false);
    server_->GetHealthCheckService()->SetServingStatus(kServiceName, false);
    const auto deadline = std::chrono::system_clock::now() +
                          std::chrono::milliseconds(static_cast<long long>(grace_seconds * 1000));
    // gRPC's Shutdown refuses new calls (GOAWAY), then waits until every client connection has
    // closed: an idle client that keeps its connection open held the server for the whole grace
    // period. So it runs beside a wait for the calls in flight, after which what is left (idle
    // connections, health watches) is closed at once.
    std::thread stopper([this, deadline] { server_->Shutdown(deadline); });
    WaitForCallsInFlight(deadline);
    grpc_server_cancel_all_calls(server_->c_server());
    stopper.join();
  }
  if (pool_) pool_->Stop();
  if (server_) server_->Wait();
}

}  // namespace astroconv::server
