// astroconv-client: the operator's command line for astroconv-server (docs/SERVING.md).
//   astroconv-client [--target ADDR] predict --assignment FILE | --random --seed S [--json] [--map
//   F] astroconv-client [--target ADDR] rank --candidates FILE | --random N --seed S [--top K]
//   [--json] astroconv-client [--target ADDR] info [--json] astroconv-client [--target ADDR] health
//   [--service NAME] [--json] astroconv-client [--target ADDR] bench --requests N --concurrency C
//   [--json]
// Exit codes: 0 OK, 1 the call failed (the gRPC code and message are printed), 2 bad usage,
// 3 health NOT_SERVING.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "astroconv/v1/convergence.grpc.pb.h"
#include "client/client_lib.h"
#include "client/prediction_map.h"
#include "core/base/flags.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/grpcpp.h"

namespace {

using astroconv::FlagHelp;
using astroconv::Flags;
using astroconv::FlagSpec;
namespace ac = astroconv::client;
namespace v1 = astroconv::v1;

constexpr char kUsage[] =
    "astroconv-client [--target ADDR] [--tls-ca F [--tls-cert F --tls-key F]] [--deadline-ms MS] "
    "COMMAND ...\n"
    "  predict --assignment FILE (JSON or CSV) | --random --seed S  [--threshold R] [--json] "
    "[--map FILE.svg|png]\n"
    "  rank    --candidates FILE (JSON) | --random N --seed S  [--top K] [--threshold R] [--json]\n"
    "  optimize --field F [--initial A.csv] [--repair D.csv [--changes K]] [--mode "
    "keep-counts|trade] [--seed S] [--budget-ms B] [--max-moves M] --out B.csv [--json]\n"
    "  info    [--json]\n"
    "  health  [--service NAME] [--json]\n"
    "  bench   --requests N --concurrency C [--seed S] [--json]\n"
    "ADDR defaults to $ASTROCONV_TARGET, else localhost:50051.";

constexpr int kExitOk = 0, kExitFailure = 1, kExitUsage = 2, kExitNotServing = 3;

int Usage(const std::string& message) {
  std::fprintf(stderr, "astroconv-client: %s\n%s\n", message.c_str(), kUsage);
  return kExitUsage;
}

// --threshold R, when given, as the request's min_convergence_rate (Predict and Rank alike).
template <typename Request>
absl::Status ApplyThreshold(const Flags& f, Request& req) {
  if (!f.Has("threshold")) return absl::OkStatus();
  auto t = f.Double("threshold", 0, 0, 1);
  if (!t.ok()) return t.status();
  req.set_min_convergence_rate(*t);
  return absl::OkStatus();
}

// "INVALID_ARGUMENT", ...: gRPC's codes are the canonical codes absl::StatusCode numbers alike.
std::string CodeName(grpc::StatusCode c) {
  const std::string name = absl::StatusCodeToString(static_cast<absl::StatusCode>(c));
  return name.empty() ? "UNKNOWN" : name;
}

int Failed(const char* what, const grpc::Status& s) {
  std::fprintf(stderr, "astroconv-client: %s failed: %s: %s\n", what,
               CodeName(s.error_code()).c_str(), s.error_message().c_str());
  return kExitFailure;
}

struct Context {
  std::shared_ptr<grpc::Channel> channel;
  ac::ChannelOptions channel_options;
  long long deadline_ms = 5000;

  void Prepare(grpc::ClientContext& ctx) const {
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(deadline_ms));
  }
};

absl::StatusOr<v1::ModelInfo> Info(const Context& c) {
  auto stub = v1::ConvergencePredictor::NewStub(c.channel);
  grpc::ClientContext ctx;
  c.Prepare(ctx);
  v1::ModelInfo info;
  const grpc::Status s = stub->GetModelInfo(&ctx, v1::ModelInfoRequest(), &info);
  if (!s.ok())
    return absl::UnavailableError(absl::StrFormat("GetModelInfo failed: %s: %s",
                                                  CodeName(s.error_code()), s.error_message()));
  return info;
}

// The prediction map (client/prediction_map.h), from the same description as the Python plot.
int DrawMap(const v1::ModelInfo& info, const v1::PredictResponse& r, const std::string& path) {
  const astroconv::Scene map = ac::PredictionMap(info, r, ac::BuiltInMapStyle());
  if (auto s = map.WriteFile(path); !s.ok()) {
    std::fprintf(stderr, "astroconv-client: --map: %s\n", std::string(s.message()).c_str());
    return kExitUsage;
  }
  return kExitOk;
}

int Predict(const Context& c, const std::vector<std::string>& args) {
  const std::vector<FlagSpec> specs = {
      {"assignment", true, "JSON or CSV file"},       {"random", false, "a random assignment"},
      {"seed", true, "seed of --random (default 1)"}, {"threshold", true, "min rate"},
      {"json", false, "print the response as JSON"},  {"map", true, "draw FILE.svg or FILE.png"}};
  auto f = Flags::Parse("predict", args, specs);
  if (!f.ok()) return Usage(std::string(f.status().message()));
  if (f->Has("assignment") == f->Has("random"))
    return Usage("predict: give --assignment FILE or --random");
  auto info = Info(c);
  if (!info.ok())
    return std::fprintf(stderr, "astroconv-client: %s\n",
                        std::string(info.status().message()).c_str()),
           kExitFailure;
  v1::PredictRequest req;
  if (f->Has("assignment")) {
    auto a = ac::ReadAssignmentFile(f->Get("assignment"));
    if (!a.ok()) return Usage(std::string(a.status().message()));
    *req.mutable_assignment() = *std::move(a);
  } else {
    auto seed = f->UInt64("seed", 1);
    if (!seed.ok()) return Usage(std::string(seed.status().message()));
    auto a = ac::RandomAssignment(*info, *seed);
    if (!a.ok()) return Usage(std::string(a.status().message()));
    *req.mutable_assignment() = *std::move(a);
  }
  if (absl::Status t = ApplyThreshold(*f, req); !t.ok()) return Usage(std::string(t.message()));
  auto stub = v1::ConvergencePredictor::NewStub(c.channel);
  grpc::ClientContext ctx;
  c.Prepare(ctx);
  v1::PredictResponse resp;
  const grpc::Status s = stub->Predict(&ctx, req, &resp);
  if (!s.ok()) return Failed("Predict", s);
  if (f->Has("map")) {
    if (int code = DrawMap(*info, resp, f->Get("map")); code != kExitOk) return code;
  }
  if (f->Has("json")) {
    std::printf("%s\n", ac::ToJson(resp).c_str());
    return kExitOk;
  }
  std::printf("bundle %s (%s, %s)\n", resp.bundle().bundle_id().c_str(), info->layout().c_str(),
              info->scenario().c_str());
  std::printf("predicted swarm convergence rate %.4f: %d of %d robots predicted to converge",
              resp.predicted_convergence_rate(), resp.predicted_converging(), resp.robots_total());
  if (resp.has_meets_threshold())
    std::printf(" (threshold %.3f %s)", req.min_convergence_rate(),
                resp.meets_threshold() ? "met" : "NOT met");
  // Bundles of the real wok name their robots: then the positioner and hole ids too.
  const bool named = resp.robots_size() > 0 && resp.robots(0).positioner_id() != 0;
  std::printf("\n%6s%s %10s %10s %6s %10s %8s\n", "robot",
              named ? absl::StrFormat(" %10s %8s", "positioner", "hole").c_str() : "", "x_mm",
              "y_mm", "conv", "decision", "P(conv)");
  for (const auto& p : resp.robots()) {
    std::printf("%6d%s %10.3f %10.3f %6s %10.4f %8.4f\n", p.robot_id(),
                named ? absl::StrFormat(" %10d %8s", p.positioner_id(), p.hole_id()).c_str() : "",
                p.x_mm(), p.y_mm(), p.offline() ? "off" : (p.converges() ? "yes" : "no"),
                p.decision_value(), p.probability());
  }
  if (f->Has("map")) std::printf("map: %s\n", f->Get("map").c_str());
  return kExitOk;
}

int Rank(const Context& c, const std::vector<std::string>& args) {
  const std::vector<FlagSpec> specs = {{"candidates", true, "JSON file {\"candidates\": [...]}"},
                                       {"random", true, "N random candidates"},
                                       {"seed", true, "first seed (default 1)"},
                                       {"top", true, "keep the best K"},
                                       {"threshold", true, "min rate"},
                                       {"json", false, "print the response as JSON"}};
  auto f = Flags::Parse("rank", args, specs);
  if (!f.ok()) return Usage(std::string(f.status().message()));
  if (f->Has("candidates") == f->Has("random"))
    return Usage("rank: give --candidates FILE or --random N");
  v1::RankRequest req;
  if (f->Has("candidates")) {
    auto r = ac::ReadCandidatesFile(f->Get("candidates"));
    if (!r.ok()) return Usage(std::string(r.status().message()));
    req = *std::move(r);
  } else {
    auto info = Info(c);
    if (!info.ok())
      return std::fprintf(stderr, "astroconv-client: %s\n",
                          std::string(info.status().message()).c_str()),
             kExitFailure;
    auto n = f->Int("random", 1, 1, 100000);
    auto seed = f->UInt64("seed", 1);
    if (!n.ok() || !seed.ok())
      return Usage(std::string((!n.ok() ? n.status() : seed.status()).message()));
    for (long long k = 0; k < *n; ++k) {
      auto a = ac::RandomAssignment(*info, *seed + static_cast<std::uint64_t>(k));
      if (!a.ok()) return Usage(std::string(a.status().message()));
      *req.add_candidates() = *std::move(a);
    }
  }
  if (f->Has("top")) {
    auto k = f->Int("top", 0, 0, 1 << 20);
    if (!k.ok()) return Usage(std::string(k.status().message()));
    req.set_top_k(static_cast<int>(*k));
  }
  if (absl::Status t = ApplyThreshold(*f, req); !t.ok()) return Usage(std::string(t.message()));
  auto stub = v1::ConvergencePredictor::NewStub(c.channel);
  grpc::ClientContext ctx;
  c.Prepare(ctx);
  v1::RankResponse resp;
  const auto t0 = std::chrono::steady_clock::now();
  const grpc::Status s = stub->RankAssignments(&ctx, req, &resp);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!s.ok()) return Failed("RankAssignments", s);
  if (f->Has("json")) {
    std::printf("%s\n", ac::ToJson(resp).c_str());
    return kExitOk;
  }
  std::printf("%d candidates ranked in %.1f ms by bundle %s\n%5s %6s %-24s %8s %6s\n",
              resp.candidates(), ms, resp.bundle().bundle_id().c_str(), "rank", "index", "label",
              "rate", "conv");
  int rank = 1;
  for (const auto& r : resp.ranked()) {
    std::printf("%5d %6d %-24s %8.4f %6d%s\n", rank++, r.index(), r.label().c_str(),
                r.predicted_convergence_rate(), r.predicted_converging(),
                r.has_meets_threshold() ? (r.meets_threshold() ? "  meets" : "  below") : "");
  }
  return kExitOk;
}

int InfoCommand(const Context& c, const std::vector<std::string>& args) {
  auto f = Flags::Parse("info", args, {{"json", false, "print JSON"}});
  if (!f.ok()) return Usage(std::string(f.status().message()));
  auto info = Info(c);
  if (!info.ok())
    return std::fprintf(stderr, "astroconv-client: %s\n",
                        std::string(info.status().message()).c_str()),
           kExitFailure;
  if (f->Has("json")) {
    v1::ModelInfo brief = *info;
    brief.clear_bases();  // 487 rows; `info` is for people and scripts asking what is served
    std::printf("%s\n", ac::ToJson(brief).c_str());
    return kExitOk;
  }
  std::printf("bundle %s (format v%u) %s\n", info->bundle().bundle_id().c_str(),
              info->bundle().format_version(), info->bundle().path().c_str());
  std::printf("layout %s, %s scenario, %d robots, features %s, %lld support vectors over %d runs\n",
              info->layout().c_str(), info->scenario().c_str(), info->robots(),
              info->features().c_str(), static_cast<long long>(info->support_vectors()),
              info->stored_runs());
  for (const auto& h : info->hyperparameters()) {
    std::printf("  NT%d: omega1 %.4g, sigma %.4g\n", h.neighbourhood_type(), h.omega1(), h.sigma());
  }
  std::printf(
      "trained on %s (checksum %s): %d runs, %d for calibration (%s)\nmade %s by: %s\nloaded %s in "
      "%.3f s\n",
      info->training_data().c_str(), info->training_checksum().c_str(), info->training_runs(),
      info->calibration_runs(), info->calibration().c_str(), info->created_utc().c_str(),
      info->command().c_str(), info->loaded_utc().c_str(), info->load_seconds());
  return kExitOk;
}

int Health(const Context& c, const std::vector<std::string>& args) {
  auto f = Flags::Parse("health", args,
                        {{"service", true, "service name (default: the whole server)"},
                         {"json", false, "print JSON"}});
  if (!f.ok()) return Usage(std::string(f.status().message()));
  auto stub = grpc::health::v1::Health::NewStub(c.channel);
  grpc::ClientContext ctx;
  c.Prepare(ctx);
  grpc::health::v1::HealthCheckRequest req;
  req.set_service(f->Get("service"));
  grpc::health::v1::HealthCheckResponse resp;
  const grpc::Status s = stub->Check(&ctx, req, &resp);
  if (!s.ok()) return Failed("Health.Check", s);
  const std::string status =
      grpc::health::v1::HealthCheckResponse::ServingStatus_Name(resp.status());
  if (f->Has("json")) {
    std::printf("{\"service\":\"%s\",\"status\":\"%s\"}\n", req.service().c_str(), status.c_str());
  } else {
    std::printf("%s\n", status.c_str());
  }
  return resp.status() == grpc::health::v1::HealthCheckResponse::SERVING ? kExitOk
                                                                         : kExitNotServing;
}

int Bench(const Context& c, const std::vector<std::string>& args) {
  const std::vector<FlagSpec> specs = {
      {"requests", true, "calls in all (default 1000)"},
      {"concurrency", true, "calls in flight (default 1)"},
      {"seed", true, "first seed of the random assignments (default 1)"},
      {"json", false, "print JSON"}};
  auto f = Flags::Parse("bench", args, specs);
  if (!f.ok()) return Usage(std::string(f.status().message()));
  auto requests = f->Int("requests", 1000, 1, 100000000);
  auto concurrency = f->Int("concurrency", 1, 1, 1024);
  auto seed = f->UInt64("seed", 1);
  if (!requests.ok() || !concurrency.ok() || !seed.ok()) {
    return Usage(std::string((!requests.ok()      ? requests.status()
                              : !concurrency.ok() ? concurrency.status()
                                                  : seed.status())
                                 .message()));
  }
  auto info = Info(c);
  if (!info.ok())
    return std::fprintf(stderr, "astroconv-client: %s\n",
                        std::string(info.status().message()).c_str()),
           kExitFailure;
  // Distinct assignments, so that no cache anywhere sees the same query twice in a row.
  std::vector<v1::PredictRequest> pool(32);
  for (size_t k = 0; k < pool.size(); ++k) {
    auto a = ac::RandomAssignment(*info, *seed + k);
    if (!a.ok()) return Usage(std::string(a.status().message()));
    *pool[k].mutable_assignment() = *std::move(a);
  }
  const int n = static_cast<int>(*requests), conc = static_cast<int>(*concurrency);
  // A few connections, as several planner processes would open.
  std::vector<std::shared_ptr<grpc::Channel>> channels;
  for (int k = 0; k < std::min(conc, 4); ++k) {
    ac::ChannelOptions o = c.channel_options;
    o.connection_index = k;
    auto ch = ac::MakeChannel(o);
    if (!ch.ok()) return Usage(std::string(ch.status().message()));
    channels.push_back(*ch);
  }
  std::vector<double> latency(static_cast<size_t>(n), 0.0);
  std::atomic<int> next{0}, errors{0};
  std::atomic<int> first_error_code{-1};
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> workers;
  for (int w = 0; w < conc; ++w) {
    workers.emplace_back([&, w] {
      auto stub =
          v1::ConvergencePredictor::NewStub(channels[static_cast<size_t>(w) % channels.size()]);
      for (int i = next++; i < n; i = next++) {
        grpc::ClientContext ctx;
        c.Prepare(ctx);
        v1::PredictResponse resp;
        const auto s0 = std::chrono::steady_clock::now();
        const grpc::Status s =
            stub->Predict(&ctx, pool[static_cast<size_t>(i) % pool.size()], &resp);
        latency[static_cast<size_t>(i)] =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - s0)
                .count();
        if (!s.ok()) {
          ++errors;
          int expected = -1;
          first_error_code.compare_exchange_strong(expected, static_cast<int>(s.error_code()));
        }
      }
    });
  }
  for (auto& t : workers) t.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<double> sorted = latency;
  std::sort(sorted.begin(), sorted.end());
  auto pct = [&](double p) {
    return sorted[std::min(sorted.size() - 1,
                           static_cast<size_t>(p * static_cast<double>(sorted.size())))];
  };
  const double qps = n / wall;
  if (f->Has("json")) {
    std::printf(
        "{\"requests\":%d,\"errors\":%d,\"p50_ms\":%.4f,\"p90_ms\":%.4f,\"p99_ms\":%.4f,\"qps\":%."
        "2f,"
        "\"concurrency\":%d,\"seconds\":%.3f,\"robots\":%d,\"bundle\":\"%s\"}\n",
        n, errors.load(), pct(0.5), pct(0.9), pct(0.99), qps, conc, wall, info->robots(),
        info->bundle().bundle_id().c_str());
  } else {
    std::printf("%d requests (%d robots each), concurrency %d, %.2f s: %.1f queries/s, %d errors\n",
                n, info->robots(), conc, wall, qps, errors.load());
    std::printf("latency ms: p50 %.3f  p90 %.3f  p99 %.3f  max %.3f\n", pct(0.5), pct(0.9),
                pct(0.99), sorted.back());
    if (errors > 0)
      std::printf("first error: %s\n",
                  CodeName(static_cast<grpc::StatusCode>(first_error_code.load())).c_str());
  }
  return errors > 0 ? kExitFailure : kExitOk;
}

int Optimize(const Context& c, const std::vector<std::string>& args) {
  const std::vector<FlagSpec> specs = {
      {"field", true, "the field CSV: target_id,x_mm,y_mm,priority"},
      {"initial", true, "the initial assignment CSV (default: the server's baseline planner)"},
      {"repair", true, "repair mode: the deadlocked robots, robot_id[,converged]"},
      {"changes", true, "repair: changes to make (default 1)"},
      {"mode", true, "keep-counts (default) or trade"},
      {"seed", true, "seed of the search (default 1)"},
      {"budget-ms", true, "the search's time budget (default 150)"},
      {"max-moves", true, "stop after this many moves too (default 0: the budget decides)"},
      {"out", true, "the assignment CSV to write"},
      {"json", false, "print the response (without the assignment) as JSON"}};
  auto f = Flags::Parse("optimize", args, specs);
  if (!f.ok()) return Usage(std::string(f.status().message()));
  if (!f->Has("field")) return Usage("optimize: --field is required");
  if (!f->Has("out")) return Usage("optimize: --out is required");
  v1::OptimizeRequest req;
  if (absl::Status s = ac::ReadFieldCsv(f->Get("field"), &req); !s.ok())
    return Usage(std::string(s.message()));
  if (f->Has("initial")) {
    auto a = ac::ReadPlannedCsv(f->Get("initial"));
    if (!a.ok()) return Usage(std::string(a.status().message()));
    *req.mutable_initial() = *std::move(a);
  }
  const std::string mode = f->Get("mode", "keep-counts");
  if (f->Has("repair")) {
    if (f->Has("mode")) return Usage("optimize: --repair is its own mode; drop --mode");
    if (absl::Status s = ac::ReadDeadlockedCsv(f->Get("repair"), &req); !s.ok())
      return Usage(std::string(s.message()));
    req.set_mode(v1::OPTIMIZE_MODE_REPAIR);
    auto k = f->Int("changes", 1, 1, 1 << 20);
    if (!k.ok()) return Usage(std::string(k.status().message()));
    req.set_repair_changes(static_cast<std::int32_t>(*k));
  } else if (mode == "keep-counts") {
    req.set_mode(v1::OPTIMIZE_MODE_KEEP_COUNTS);
  } else if (mode == "trade") {
    req.set_mode(v1::OPTIMIZE_MODE_TRADE);
  } else {
    return Usage("optimize: --mode is keep-counts or trade, not '" + mode + "'");
  }
  auto seed = f->UInt64("seed", 1);
  auto budget = f->Int("budget-ms", 150, 0, 1 << 30);
  auto moves = f->Int("max-moves", 0, 0, 1LL << 40);
  for (const absl::Status& s : {seed.status(), budget.status(), moves.status()})
    if (!s.ok()) return Usage(std::string(s.message()));
  req.set_seed(*seed);
  req.set_budget_ms(static_cast<std::uint32_t>(*budget));
  req.set_max_moves(static_cast<std::uint64_t>(*moves));
  auto stub = v1::ConvergencePredictor::NewStub(c.channel);
  grpc::ClientContext ctx;
  c.Prepare(ctx);
  v1::OptimizeResponse resp;
  const auto t0 = std::chrono::steady_clock::now();
  const grpc::Status s = stub->OptimizeAssignment(&ctx, req, &resp);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!s.ok()) return Failed("OptimizeAssignment", s);
  if (absl::Status w = ac::WritePlannedCsv(f->Get("out"), resp.assignment()); !w.ok()) {
    std::fprintf(stderr, "astroconv-client: %s\n", std::string(w.message()).c_str());
    return kExitFailure;
  }
  int science = 0;
  for (const auto& r : resp.assignment().robots()) science += r.has_target_id() ? 1 : 0;
  if (f->Has("json")) {
    v1::OptimizeResponse summary = resp;
    summary.clear_assignment();
    std::string json = ac::ToJson(summary);
    json.pop_back();  // the closing brace
    std::printf("%s%s\"science\":%d,\"call_ms\":%.3f,\"out\":\"%s\"}\n", json.c_str(),
                json.size() > 1 ? "," : "", science, ms, f->Get("out").c_str());
    return kExitOk;
  }
  std::printf(
      "objective %.3f -> %.3f: %lld moves tried, %lld accepted, search %.1f ms, call %.1f ms; "
      "%d robots with a science target -> %s\n",
      resp.objective_before(), resp.objective_after(), static_cast<long long>(resp.moves_tried()),
      static_cast<long long>(resp.moves_accepted()), resp.elapsed_ms(), ms, science,
      f->Get("out").c_str());
  for (const auto& ch : resp.changes()) {
    if (ch.give_up())
      std::printf("robot %d: give up its target\n", ch.robot_id());
    else
      std::printf("robot %d: retarget to %lld\n", ch.robot_id(),
                  static_cast<long long>(ch.target_id()));
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  // Global flags come before the command.
  std::vector<std::string> global;
  size_t k = 0;
  while (k < args.size() && args[k].rfind("--", 0) == 0) {
    global.push_back(args[k]);
    const bool has_value = args[k].find('=') == std::string::npos && args[k] != "--help";
    if (has_value && k + 1 < args.size()) global.push_back(args[++k]);
    ++k;
  }
  if (k >= args.size()) {
    if (std::find(global.begin(), global.end(), "--help") != global.end()) {
      std::printf("%s\n", kUsage);
      return kExitOk;
    }
    return Usage("no command");
  }
  const std::string command = args[k];
  const std::vector<std::string> rest(args.begin() + static_cast<std::ptrdiff_t>(k + 1),
                                      args.end());
  const std::vector<FlagSpec> specs = {
      {"target", true, "server address (default $ASTROCONV_TARGET or localhost:50051)"},
      {"tls-ca", true, "PEM roots: connect with TLS"},
      {"tls-cert", true, "client certificate (mTLS)"},
      {"tls-key", true, "client key (mTLS)"},
      {"tls-server-name", true, "name to check in the server's certificate"},
      {"deadline-ms", true, "per-call deadline (default 5000)"},
      {"help", false, "usage"}};
  auto g = Flags::Parse("astroconv-client", global, specs);
  if (!g.ok()) return Usage(std::string(g.status().message()));
  Flags gf = *std::move(g);
  gf.FillFromEnvironment(specs, "ASTROCONV_");
  Context c;
  c.channel_options.target = gf.Get("target", "localhost:50051");
  c.channel_options.tls_ca = gf.Get("tls-ca");
  c.channel_options.tls_cert = gf.Get("tls-cert");
  c.channel_options.tls_key = gf.Get("tls-key");
  c.channel_options.tls_server_name = gf.Get("tls-server-name");
  auto deadline = gf.Int("deadline-ms", 5000, 1, 3600000);
  if (!deadline.ok()) return Usage(std::string(deadline.status().message()));
  c.deadline_ms = *deadline;
  auto channel = ac::MakeChannel(c.channel_options);
  if (!channel.ok()) return Usage(std::string(channel.status().message()));
  c.channel = *channel;
  if (command == "predict") return Predict(c, rest);
  if (command == "rank") return Rank(c, rest);
  if (command == "optimize") return Optimize(c, rest);
  if (command == "info") return InfoCommand(c, rest);
  if (command == "health") return Health(c, rest);
  if (command == "bench") return Bench(c, rest);
  return Usage("unknown command '" + command + "'");
}
