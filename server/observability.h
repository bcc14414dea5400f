// Logs (spdlog, text or one JSON object per line) and Prometheus metrics (prometheus-cpp).
#ifndef ASTROCONV_SERVER_OBSERVABILITY_H_
#define ASTROCONV_SERVER_OBSERVABILITY_H_

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "core/base/mutex.h"
#include "prometheus/counter.h"
#include "prometheus/exposer.h"
#include "prometheus/family.h"
#include "prometheus/gauge.h"
#include "prometheus/histogram.h"
#include "prometheus/registry.h"

namespace astroconv::server {

enum class LogFormat { kText, kJson };

// Sets spdlog's default logger: stderr, text ("2026-12-13 18:00:00.123 info message k=v") or
// JSON ({"ts":..,"level":..,"msg":..,k:v}).
void InitLogging(LogFormat format);

// One log line with structured fields.
void Log(int spdlog_level, const std::string& message,
         const std::vector<std::pair<std::string, std::string>>& fields = {});
void LogInfo(const std::string& message,
             const std::vector<std::pair<std::string, std::string>>& fields = {});
void LogWarn(const std::string& message,
             const std::vector<std::pair<std::string, std::string>>& fields = {});
void LogError(const std::string& message,
              const std::vector<std::pair<std::string, std::string>>& fields = {});

class Metrics {
 public:
  Metrics();
  // Serves /metrics on `address` ("host:port"). Error: UNAVAILABLE when it cannot bind.
  absl::Status Expose(const std::string& address);

  void RecordRequest(const std::string& method, const std::string& code, double seconds);
  void SetBundle(const std::string& bundle_id, const std::string& path, double load_seconds);
  void RecordReload(bool ok);
  void SetServing(bool serving);

  std::shared_ptr<prometheus::Registry> registry() const { return registry_; }

 private:
  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  prometheus::Family<prometheus::Counter>& requests_;
  prometheus::Family<prometheus::Histogram>& latency_;
  prometheus::Family<prometheus::Gauge>& bundle_;
  prometheus::Family<prometheus::Counter>& reloads_;
  prometheus::Gauge& load_seconds_;
  prometheus::Gauge& serving_;
  Mutex mu_;
  prometheus::Gauge* bundle_gauge_ ABSL_GUARDED_BY(mu_) = nullptr;
  std::map<std::string, prometheus::Histogram*> histograms_ ABSL_GUARDED_BY(mu_);
};

}  // namespace astroconv::server

#endif  // ASTROCONV_SERVER_OBSERVABILITY_H_
