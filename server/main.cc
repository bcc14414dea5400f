// astroconv-server: serves a model bundle over gRPC (docs/SERVING.md).
//
// Signals: SIGHUP reloads the bundle; SIGTERM and SIGINT shut down gracefully (health
// NOT_SERVING, in-flight calls finish within --shutdown-grace seconds, exit 0). The bundle file
// is also watched (every --watch-interval seconds) and reloaded when it changes.
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/base/flags.h"
#include "server/server.h"
#include "spdlog/spdlog.h"

namespace {

using astroconv::FlagHelp;
using astroconv::Flags;
using astroconv::FlagSpec;
namespace srv = astroconv::server;

constexpr char kUsage[] =
    "astroconv-server --models BUNDLE --listen ADDR [--threads N] [--metrics-listen ADDR]\n"
    "                 [--tls-cert F --tls-key F [--tls-client-ca F]] [--log-format text|json]\n"
    "Every flag can also be set by an environment variable: --metrics-listen by "
    "ASTROCONV_METRICS_LISTEN, ...;\n"
    "flags win. SIGHUP reloads the bundle; SIGTERM/SIGINT shut down gracefully.";

std::vector<FlagSpec> Specs() {
  return {
      {"models", true, "model bundle to serve (ASTROCONV_MODELS)"},
      {"listen", true, "gRPC address, host:port (default 0.0.0.0:50051; port 0 picks a free one)"},
      {"threads", true, "evaluator threads (default: all cores)"},
      {"query-threads", true, "cores one Predict may use while the others are idle (default 2)"},
      {"metrics-listen", true, "Prometheus /metrics address, host:port (default: none)"},
      {"tls-cert", true, "server certificate chain, PEM"},
      {"tls-key", true, "server private key, PEM"},
      {"tls-client-ca", true, "CA bundle, PEM: require and verify client certificates (mTLS)"},
      {"log-format", true, "text (default) or json"},
      {"max-message-bytes", true,
       "largest request (default: the largest legitimate request for the bundle's robots and "
       "--max-candidates, 13.2 MB for 487 robots); larger: RESOURCE_EXHAUSTED"},
      {"max-candidates", true, "most candidates per RankAssignments call (default 1024)"},
      {"max-field-targets", true,
       "most field targets per OptimizeAssignment call (default 20000); more: RESOURCE_EXHAUSTED"},
      {"max-queue", true,
       "calls waiting for an evaluator thread before RESOURCE_EXHAUSTED (default 256)"},
      {"shutdown-grace", true, "seconds in-flight calls get to finish on SIGTERM (default 10)"},
      {"watch-interval", true,
       "seconds between checks of the bundle file for changes (default 1; 0: off)"},
      {"port-file", true, "write the bound port here once serving (for port 0)"},
      {"help", false, "this text"},
  };
}

int Fail(const std::string& message, int code) {
  std::fprintf(stderr, "astroconv-server: %s\n", message.c_str());
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  const auto start = std::chrono::steady_clock::now();
  // Signals are taken by the loop below (sigtimedwait), so block them before any thread exists.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGHUP);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  const std::vector<FlagSpec> specs = Specs();
  auto parsed =
      Flags::Parse("astroconv-server", std::vector<std::string>(argv + 1, argv + argc), specs);
  if (!parsed.ok()) return Fail(std::string(parsed.status().message()) + "\n" + kUsage, 2);
  Flags flags = *std::move(parsed);
  if (flags.Has("help")) {
    std::printf("%s\n\n%s", kUsage, FlagHelp(specs).c_str());
    return 0;
  }
  const std::vector<std::string> from_env = flags.FillFromEnvironment(specs, "ASTROCONV_");
  const std::string log_format = flags.Get("log-format", "text");
  if (log_format != "text" && log_format != "json")
    return Fail("--log-format: expected text or json, got '" + log_format + "'", 2);
  srv::InitLogging(log_format == "json" ? srv::LogFormat::kJson : srv::LogFormat::kText);

  srv::ServerOptions o;
  o.models = flags.Get("models");
  if (o.models.empty())
    return Fail(std::string("--models (or ASTROCONV_MODELS) is required\n") + kUsage, 2);
  o.listen = flags.Get("listen", o.listen);
  o.metrics_listen = flags.Get("metrics-listen");
  o.tls_cert = flags.Get("tls-cert");
  o.tls_key = flags.Get("tls-key");
  o.tls_client_ca = flags.Get("tls-client-ca");
  auto threads = flags.Int("threads", 0, 0, 256);
  auto max_bytes = flags.Int("max-message-bytes", o.max_message_bytes, 1024, 1LL << 30);
  auto max_candidates = flags.Int("max-candidates", o.max_candidates, 1, 1 << 20);
  auto max_field = flags.Int("max-field-targets", o.max_field_targets, 1, 1 << 22);
  auto max_queue = flags.Int("max-queue", o.max_queue, 1, 1 << 20);
  auto query_threads = flags.Int("query-threads", o.query_threads, 1, 64);
  auto grace = flags.Double("shutdown-grace", 10.0, 0.0, 3600.0);
  auto watch = flags.Double("watch-interval", 1.0, 0.0, 3600.0);
  for (const absl::Status& s :
       {threads.status(), max_bytes.status(), max_candidates.status(), max_field.status(),
        max_queue.status(), query_threads.status(), grace.status(), watch.status()}) {
    if (!s.ok()) return Fail(std::string(s.message()), 2);
  }
  o.threads = static_cast<int>(*threads);
  o.max_message_bytes = static_cast<int>(*max_bytes);
  o.max_candidates = static_cast<int>(*max_candidates);
  o.max_field_targets = static_cast<int>(*max_field);
  o.max_queue = static_cast<int>(*max_queue);
  o.query_threads = static_cast<int>(*query_threads);

  auto server = srv::ConvergenceServer::Start(o);
  if (!server.ok()) {
    srv::LogError("cannot start", {{"error", std::string(server.status().message())}});
    return Fail(std::string(server.status().message()),
                server.status().code() == absl::StatusCode::kInvalidArgument ? 2 : 1);
  }
  const auto model = (*server)->model();
  const double startup =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  srv::LogInfo("serving",
               {{"listen", o.listen},
                {"port", std::to_string((*server)->port())},
                {"bundle", model->ref.bundle_id()},
                {"path", o.models},
                {"robots", std::to_string(model->rules.robots())},
                {"scenario", std::string(astroconv::ScenarioName(model->rules.scenario))},
                {"tls", o.tls_cert.empty() ? "off" : (o.tls_client_ca.empty() ? "tls" : "mtls")},
                {"metrics", o.metrics_listen.empty() ? "off" : o.metrics_listen},
                {"load_seconds", absl::StrFormat("%.3f", model->load_seconds)},
                {"startup_seconds", absl::StrFormat("%.3f", startup)},
                {"max_message_bytes", std::to_string((*server)->options().max_message_bytes)},
                {"env", absl::StrJoin(from_env, ",")}});
  if (flags.Has("port-file")) {
    const std::string tmp = flags.Get("port-file") + ".tmp";
    std::ofstream(tmp) << (*server)->port() << "\n";
    std::rename(tmp.c_str(), flags.Get("port-file").c_str());
  }

  const long long interval_ms = *watch > 0 ? static_cast<long long>(*watch * 1000) : 1000;
  for (;;) {
    timespec timeout{static_cast<time_t>(interval_ms / 1000),
                     static_cast<long>((interval_ms % 1000) * 1000000)};
    const int sig = sigtimedwait(&signals, nullptr, &timeout);
    if (sig == SIGHUP) {
      (void)(*server)->Reload("SIGHUP");
    } else if (sig == SIGTERM || sig == SIGINT) {
      srv::LogInfo("shutting down", {{"signal", sig == SIGTERM ? "SIGTERM" : "SIGINT"},
                                     {"grace_seconds", absl::StrFormat("%g", *grace)}});
      (*server)->Shutdown(*grace);
      srv::LogInfo("stopped");
      // Every call is answered and the log flushed: exit without running the destructors. The
      // metrics endpoint's web server (civetweb) would take another 1-2 s to notice its stop
      // flag (it polls its socket on a 2 s quantum), and a scheduler restarts this server often.
      spdlog::shutdown();
      std::fflush(nullptr);
      std::_Exit(0);
    } else if (*watch > 0) {
      (*server)->ReloadIfChanged();
    }
  }
}
