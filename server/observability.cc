#include "server/observability.h"

#include <atomic>
#include <exception>

#include "absl/strings/str_format.h"
#include "core/base/json_writer.h"
#include "spdlog/sinks/stdout_sinks.h"
#include "spdlog/spdlog.h"

namespace astroconv::server {
namespace {

std::atomic<LogFormat> g_format{LogFormat::kText};

}  // namespace

void InitLogging(LogFormat format) {
  g_format = format;
  auto logger = spdlog::stderr_logger_mt("astroconv-server");
  if (format == LogFormat::kJson) {
    logger->set_pattern(R"({"ts":"%Y-%m-%dT%H:%M:%S.%eZ","level":"%l",%v})",
                        spdlog::pattern_time_type::utc);
  } else {
    logger->set_pattern("%Y-%m-%d %H:%M:%S.%e %l %v", spdlog::pattern_time_type::utc);
  }
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
}

void Log(int level, const std::string& message,
         const std::vector<std::pair<std::string, std::string>>& fields) {
  std::string line;
  if (g_format == LogFormat::kJson) {
    line = "\"msg\":";
    line += JsonEscape(message);
    for (const auto& [k, v] : fields) {
      line += ',';
      line += JsonEscape(k);
      line += ':';
      line += JsonEscape(v);
    }
  } else {
    line = message;
    for (const auto& [k, v] : fields) line += " " + k + "=" + v;
  }
  spdlog::log(static_cast<spdlog::level::level_enum>(level), "{}", line);
}

void LogInfo(const std::string& m, const std::vector<std::pair<std::string, std::string>>& f) {
  Log(spdlog::level::info, m, f);
}
void LogWarn(const std::string& m, const std::vector<std::pair<std::string, std::string>>& f) {
  Log(spdlog::level::warn, m, f);
}
void LogError(const std::string& m, const std::vector<std::pair<std::string, std::string>>& f) {
  Log(spdlog::level::err, m, f);
}

Metrics::Metrics()
    : registry_(std::make_shared<prometheus::Registry>()),
      requests_(prometheus::BuildCounter()
                    .Name("astroconv_requests_total")
                    .Help("Requests answered, by method and gRPC status code")
                    .Register(*registry_)),
      latency_(prometheus::BuildHistogram()
                   .Name("astroconv_request_duration_seconds")
                   .Help("Time from the call's arrival to its answer, by method")
                   .Register(*registry_)),
      bundle_(prometheus::BuildGauge()
                  .Name("astroconv_bundle_info")
                  .Help("The bundle being served (value 1), by bundle id and path")
                  .Register(*registry_)),
      reloads_(prometheus::BuildCounter()
                   .Name("astroconv_bundle_reloads_total")
                   .Help("Bundle reloads (SIGHUP or file change), by result")
                   .Register(*registry_)),
      load_seconds_(prometheus::BuildGauge()
                        .Name("astroconv_bundle_load_seconds")
                        .Help("How long loading the served bundle took")
                        .Register(*registry_)
                        .Add({})),
      serving_(prometheus::BuildGauge()
                   .Name("astroconv_serving")
                   .Help("1 while the server reports SERVING, 0 while it drains")
                   .Register(*registry_)
                   .Add({})) {}

absl::Status Metrics::Expose(const std::string& address) {
  try {
    exposer_ = std::make_unique<prometheus::Exposer>(address);
  } catch (const std::exception& e) {
    return absl::UnavailableError(absl::StrFormat("--metrics-listen %s: %s", address, e.what()));
  }
  exposer_->RegisterCollectable(registry_);
  return absl::OkStatus();
}

void Metrics::RecordRequest(const std::string& method, const std::string& code, double seconds) {
  requests_.Add({{"method", method}, {"code", code}}).Increment();
  prometheus::Histogram* h = nullptr;
  {
    MutexLock lock(&mu_);
    auto it = histograms_.find(method);
    if (it == histograms_.end()) {
      const prometheus::Histogram::BucketBoundaries buckets = {
          0.0005, 0.001, 0.002, 0.003, 0.005, 0.0075, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5};
      it = histograms_.emplace(method, &latency_.Add({{"method", method}}, buckets)).first;
    }
    h = it->second;
  }
  h->Observe(seconds);
}

void Metrics::SetBundle(const std::string& bundle_id, const std::string& path,
                        double load_seconds) {
  MutexLock lock(&mu_);
  if (bundle_gauge_ != nullptr) bundle_.Remove(bundle_gauge_);
  bundle_gauge_ = &bundle_.Add({{"bundle_id", bundle_id}, {"path", path}});
  bundle_gauge_->Set(1);
  load_seconds_.Set(load_seconds);
}

void Metrics::RecordReload(bool ok) {
  reloads_.Add({{"result", ok ? "ok" : "failed"}}).Increment();
}

void Metrics::SetServing(bool serving) { serving_.Set(serving ? 1 : 0); }

}  // namespace astroconv::server
