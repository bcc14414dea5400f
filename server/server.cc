#include "server/server.h"

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include "absl/strings/str_format.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "grpcpp/security/server_credentials.h"

namespace astroconv::server {
namespace {

constexpr char kServiceName[] = "astroconv.v1.ConvergencePredictor";

absl::StatusOr<std::string> ReadFile(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::InvalidArgumentError(absl::StrFormat("%s %s: cannot read", what, path));
  std::stringstream ss;
  ss << in.rdbuf();
  if (ss.str().empty()) return absl::InvalidArgumentError(absl::StrFormat("%s %s: empty", what, path));
  return ss.str();
}

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> Credentials(const ServerOptions& o) {
  if (o.tls_cert.empty() != o.tls_key.empty()) {
    return absl::InvalidArgumentError("--tls-cert and --tls-key go together");
  }
  if (o.tls_cert.empty()) {
    if (!o.tls_client_ca.empty()) return absl::InvalidArgumentError("--tls-client-ca needs --tls-cert and --tls-key");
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

absl::StatusOr<std::unique_ptr<ConvergenceServer>> ConvergenceServer::Start(const ServerOptions& options) {
  std::unique_ptr<ConvergenceServer> s(new ConvergenceServer(options));
  auto credentials = Credentials(options);
  if (!credentials.ok()) return credentials.status();
  s->last_seen_ = Identify(options.models);
  auto model = LoadServedModel(options.models, options.max_candidates, options.query_threads);
  if (!model.ok()) return model.status();
  s->store_.Set(*model);
  s->metrics_.SetBundle((*model)->ref.bundle_id(), options.models, (*model)->load_seconds);
  if (!options.metrics_listen.empty()) {
    if (auto st = s->metrics_.Expose(options.metrics_listen); !st.ok()) return st;
  }
  const int threads = options.threads > 0 ? options.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  s->pool_ = std::make_unique<WorkerPool>(threads, options.max_queue);
  s->service_ = std::make_unique<ConvergenceService>(s->store_, *s->pool_, &s->metrics_);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options.listen, *credentials, &s->port_);
  builder.RegisterService(s->service_.get());
  builder.SetMaxReceiveMessageSize(options.max_message_bytes);
  builder.SetMaxSendMessageSize(options.max_message_bytes);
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
  std::lock_guard<std::mutex> lock(reload_mu_);
  last_seen_ = Identify(options_.models);
  auto model = LoadServedModel(options_.models, options_.max_candidates, options_.query_threads);
  if (!model.ok()) {
    metrics_.RecordReload(false);
    LogError("reload refused; the old bundle keeps serving",
             {{"reason", reason}, {"path", options_.models}, {"error", std::string(model.status().message())},
              {"serving_bundle", store_.Get()->ref.bundle_id()}});
    return model.status();
  }
  const std::string old_id = store_.Get()->ref.bundle_id();
  store_.Set(*model);
  metrics_.RecordReload(true);
  metrics_.SetBundle((*model)->ref.bundle_id(), options_.models, (*model)->load_seconds);
  LogInfo("bundle reloaded", {{"reason", reason}, {"path", options_.models}, {"old_bundle", old_id},
                              {"bundle", (*model)->ref.bundle_id()},
                              {"load_seconds", absl::StrFormat("%.3f", (*model)->load_seconds)}});
  return absl::OkStatus();
}

bool ConvergenceServer::ReloadIfChanged() {
  const FileId now = Identify(options_.models);
  {
    std::lock_guard<std::mutex> lock(reload_mu_);
    if (now == last_seen_ || now.ino == 0) return false;  // unchanged, or missing (keep serving)
  }
  (void)Reload("bundle file changed");
  return true;
}

std::shared_ptr<grpc::Channel> ConvergenceServer::InProcessChannel() {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(options_.max_message_bytes);
  args.SetMaxSendMessageSize(options_.max_message_bytes);
  return server_->InProcessChannel(args);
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
    server_->Shutdown(deadline);
  }
  if (pool_) pool_->Stop();
  if (server_) server_->Wait();
}

}  // namespace astroconv::server
