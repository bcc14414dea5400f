// The server as its callers see it: a table of bad requests (over a loopback port and
// in-process), hot reloads under load, a corrupt bundle on reload, TLS and mTLS.
#include "server/server.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_format.h"
#include "astroconv/v1/convergence.grpc.pb.h"
#include "client/client_lib.h"
#include "core/eval/fast_evaluator.h"
#include "core/learn/bundle_builder.h"
#include "core/learn/trainer.h"
#include "core/model/model_bundle.h"
#include "core/plan/field.h"
#include "core/plan/optimizer.h"
#include "core/plan/plan_geometry.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/generic/generic_stub.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "prometheus/client_metric.h"
#include "prometheus/metric_family.h"
#include "server/validation.h"
#include "tests/synthetic_dataset.h"
#include "tests/test_paths.h"

namespace astroconv {
namespace {

using server::ConvergenceServer;
using server::ServerOptions;
using server::WorkerPool;

constexpr int kRobots = 19;

// Trains and saves a small bundle (hex-19) for `scenario`; `seed` changes the data, hence the id.
// `named`: the bundle names robot i positioner 2000 + i in hole "H<i>", as sdss-v-apo bundles do.
std::string MakeBundle(const std::string& dir, const std::string& name, Scenario scenario,
                       std::uint64_t seed, bool named = false) {
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  std::vector<RobotSite> sites = plane.robots();
  for (RobotSite& r : sites) {
    r.positioner_id = 2000 + r.id;
    r.hole_id = absl::StrFormat("H%d", r.id);
  }
  const FocalPlane names = *FocalPlane::FromSites(plane.name(), plane.pitch_mm(), sites, {});
  const Dataset data = SyntheticDataset(
      plane, 120, scenario,
      [&](const Assignment& a, int i) {
        return a.targets[static_cast<size_t>(i)].x > plane.robot(i).base.x;
      },
      seed);
  const FeatureBuilder features(plane, scenario == Scenario::kGeneralized);
  std::vector<int> train, calib;
  for (int r = 0; r < 120; ++r) (r % 6 == 0 ? calib : train).push_back(r);
  std::vector<RobotModel> models;
  for (int i = 0; i < kRobots; ++i)
    models.push_back(*TrainRobot(data, features, i, Hyper{0.8, 1.2, 0}, train, calib));
  BundleInfo info;
  info.layout = plane.name();
  info.scenario = scenario;
  info.hyper = HyperTable({{6, {0.8, 1.2, 0}}});
  info.command = "server_test";
  const std::string path = dir + "/" + name;
  EXPECT_TRUE(
      BuildBundle(info, data, std::move(models), named ? &names : nullptr)->Save(path).ok());
  return path;
}

v1::Assignment ValidAssignment(const ConvergenceServer& s, std::uint64_t seed) {
  return *client::RandomAssignment(server::ModelInfoOf(*s.model()), seed);
}

class ServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::TempDir("server"));
    gen_a_ = new std::string(MakeBundle(*dir_, "gen-a.bundle", Scenario::kGeneralized, 1));
    gen_b_ = new std::string(MakeBundle(*dir_, "gen-b.bundle", Scenario::kGeneralized, 2));
    cons_ = new std::string(MakeBundle(*dir_, "cons.bundle", Scenario::kConstrained, 3));
    named_ = new std::string(MakeBundle(*dir_, "named.bundle", Scenario::kConstrained, 4, true));
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
    delete gen_a_;
    delete gen_b_;
    delete cons_;
    delete named_;
  }
  std::unique_ptr<ConvergenceServer> Start(const std::string& bundle, ServerOptions o = {}) {
    o.models = bundle;
    o.listen = "127.0.0.1:0";
    o.threads = 2;
    auto s = ConvergenceServer::Start(o);
    EXPECT_TRUE(s.ok()) << s.status();
    return s.ok() ? *std::move(s) : nullptr;
  }
  static std::shared_ptr<grpc::Channel> Loopback(const ConvergenceServer& s) {
    return grpc::CreateChannel("127.0.0.1:" + std::to_string(s.port()),
                               grpc::InsecureChannelCredentials());
  }
  static std::string* dir_;
  static std::string* gen_a_;
  static std::string* gen_b_;
  static std::string* cons_;
  static std::string* named_;
};
std::string* ServerTest::dir_ = nullptr;
std::string* ServerTest::gen_a_ = nullptr;
std::string* ServerTest::gen_b_ = nullptr;
std::string* ServerTest::cons_ = nullptr;
std::string* ServerTest::named_ = nullptr;

// One row of the bad-request table: a call, the code it must get, and a part of its message.
struct BadCall {
  std::string name;
  grpc::StatusCode code;
  std::string message;
  std::function<grpc::Status(v1::ConvergencePredictor::Stub&, const v1::Assignment&)> call;
};

grpc::Status CallPredict(v1::ConvergencePredictor::Stub& stub, const v1::PredictRequest& req,
                         std::chrono::milliseconds deadline = std::chrono::milliseconds(5000)) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + deadline);
  v1::PredictResponse resp;
  return stub.Predict(&ctx, req, &resp);
}

grpc::Status CallRank(v1::ConvergencePredictor::Stub& stub, const v1::RankRequest& req) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  v1::RankResponse resp;
  return stub.RankAssignments(&ctx, req, &resp);
}

// A PredictRequest from `a` changed by `edit`.
BadCall Predict(std::string name, grpc::StatusCode code, std::string message,
                std::function<void(v1::PredictRequest&)> edit) {
  return {std::move(name), code, std::move(message),
          [edit](v1::ConvergencePredictor::Stub& stub, const v1::Assignment& a) {
            v1::PredictRequest req;
            *req.mutable_assignment() = a;
            edit(req);
            return CallPredict(stub, req);
          }};
}

BadCall Rank(std::string name, grpc::StatusCode code, std::string message,
             std::function<void(v1::RankRequest&)> edit) {
  return {std::move(name), code, std::move(message),
          [edit](v1::ConvergencePredictor::Stub& stub, const v1::Assignment& a) {
            v1::RankRequest req;
            for (int k = 0; k < 3; ++k) *req.add_candidates() = a;
            edit(req);
            return CallRank(stub, req);
          }};
}

v1::RobotTarget* Robot(v1::PredictRequest& r, int k) {
  return r.mutable_assignment()->mutable_targets(k);
}

std::vector<BadCall> BadCalls() {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  using C = grpc::StatusCode;
  return {
      Predict("no assignment", C::INVALID_ARGUMENT, "assignment: missing",
              [](auto& r) { r.clear_assignment(); }),
      Predict("empty assignment", C::INVALID_ARGUMENT, "assignment.targets: empty",
              [](auto& r) { r.mutable_assignment()->clear_targets(); }),
      Predict("one robot missing", C::INVALID_ARGUMENT, "robot 18 missing",
              [](auto& r) { r.mutable_assignment()->mutable_targets()->RemoveLast(); }),
      Predict("robot given twice", C::INVALID_ARGUMENT, "robot 3 given twice",
              [](auto& r) { Robot(r, 5)->set_robot_id(3); }),
      Predict("robot given twice, last", C::INVALID_ARGUMENT, "given twice",
              [](auto& r) { *r.mutable_assignment()->add_targets() = r.assignment().targets(0); }),
      Predict("unknown robot id", C::INVALID_ARGUMENT, "unknown robot 19",
              [](auto& r) { Robot(r, 2)->set_robot_id(19); }),
      Predict("huge robot id", C::INVALID_ARGUMENT, "unknown robot 2147483647",
              [](auto& r) { Robot(r, 2)->set_robot_id(2147483647); }),
      Predict("negative robot id", C::INVALID_ARGUMENT, "unknown robot -1",
              [](auto& r) { Robot(r, 0)->set_robot_id(-1); }),
      Predict("x NaN", C::INVALID_ARGUMENT, "(robot 4).x_mm: not a finite number",
              [=](auto& r) { Robot(r, 4)->set_x_mm(nan); }),
      Predict("y NaN", C::INVALID_ARGUMENT, "(robot 7).y_mm: not a finite number",
              [=](auto& r) { Robot(r, 7)->set_y_mm(nan); }),
      Predict("x +inf", C::INVALID_ARGUMENT, "(robot 1).x_mm",
              [=](auto& r) { Robot(r, 1)->set_x_mm(inf); }),
      Predict("y -inf", C::INVALID_ARGUMENT, "(robot 9).y_mm",
              [=](auto& r) { Robot(r, 9)->set_y_mm(-inf); }),
      Predict("last robot's y NaN", C::INVALID_ARGUMENT, "(robot 18).y_mm",
              [=](auto& r) { Robot(r, 18)->set_y_mm(nan); }),
      Predict("target beyond reach", C::INVALID_ARGUMENT, "(robot 6): target",
              [](auto& r) { Robot(r, 6)->set_x_mm(Robot(r, 6)->x_mm() + 100); }),
      Predict("target at the base (inside the annulus)", C::INVALID_ARGUMENT,
              "its reach is 7.6..22.4 mm",
              [](auto& r) {
                Robot(r, 0)->set_x_mm(0.0);
                Robot(r, 0)->set_y_mm(0.0);
              }),
      Predict("target far off the plane", C::INVALID_ARGUMENT, "(robot 2): target",
              [](auto& r) { Robot(r, 2)->set_y_mm(1e300); }),
      Predict("parity missing (generalized)", C::INVALID_ARGUMENT, "(robot 3).parity: required",
              [](auto& r) { Robot(r, 3)->set_parity(v1::PARITY_UNSPECIFIED); }),
      Predict("parity invalid value", C::INVALID_ARGUMENT, "(robot 5).parity: invalid value 7",
              [](auto& r) { Robot(r, 5)->set_parity(static_cast<v1::Parity>(7)); }),
      Predict("parity negative value", C::INVALID_ARGUMENT, "parity: invalid value -2",
              [](auto& r) { Robot(r, 5)->set_parity(static_cast<v1::Parity>(-2)); }),
      Predict("threshold above 1", C::INVALID_ARGUMENT, "min_convergence_rate: 1.5",
              [](auto& r) { r.set_min_convergence_rate(1.5); }),
      Predict("threshold negative", C::INVALID_ARGUMENT, "min_convergence_rate",
              [](auto& r) { r.set_min_convergence_rate(-0.01); }),
      Predict("threshold NaN", C::INVALID_ARGUMENT, "min_convergence_rate",
              [=](auto& r) { r.set_min_convergence_rate(nan); }),
      Predict("coordinate of 1e308: bounded numbers, a finite distance", C::INVALID_ARGUMENT,
              "is 1e+308 mm from the robot's base", [](auto& r) { Robot(r, 2)->set_x_mm(1e308); }),
      Predict("label over 256 bytes", C::INVALID_ARGUMENT,
              "assignment.label: 257 bytes; a label has at most 256",
              [](auto& r) { r.mutable_assignment()->set_label(std::string(257, 'x')); }),
      Predict("oversized message", C::RESOURCE_EXHAUSTED, "",
              [](auto& r) { r.mutable_assignment()->set_label(std::string(200000, 'x')); }),
      Rank("no candidates", C::INVALID_ARGUMENT, "candidates: empty",
           [](auto& r) { r.clear_candidates(); }),
      Rank("too many candidates", C::INVALID_ARGUMENT, "at most 8",
           [](auto& r) {
             while (r.candidates_size() < 9) *r.add_candidates() = r.candidates(0);
           }),
      Rank("negative top_k", C::INVALID_ARGUMENT, "top_k: -1", [](auto& r) { r.set_top_k(-1); }),
      Rank("threshold above 1", C::INVALID_ARGUMENT, "min_convergence_rate",
           [](auto& r) { r.set_min_convergence_rate(2.0); }),
      Rank("a candidate with NaN", C::INVALID_ARGUMENT, "candidates[2].targets[4] (robot 4).x_mm",
           [=](auto& r) { r.mutable_candidates(2)->mutable_targets(4)->set_x_mm(nan); }),
      Rank("a candidate with a robot missing", C::INVALID_ARGUMENT,
           "candidates[1].targets: robot 18 missing",
           [](auto& r) { r.mutable_candidates(1)->mutable_targets()->RemoveLast(); }),
      Rank("an empty candidate", C::INVALID_ARGUMENT, "candidates[0].targets: empty",
           [](auto& r) { r.mutable_candidates(0)->clear_targets(); }),
      Rank("a candidate's label over 256 bytes", C::INVALID_ARGUMENT,
           "candidates[1].label: 300 bytes",
           [](auto& r) { r.mutable_candidates(1)->set_label(std::string(300, 'y')); }),
      Rank("oversized message", C::RESOURCE_EXHAUSTED, "",
           [](auto& r) { r.mutable_candidates(0)->set_label(std::string(200000, 'y')); }),
      {"deadline already passed", C::DEADLINE_EXCEEDED, "",
       [](v1::ConvergencePredictor::Stub& stub, const v1::Assignment& a) {
         v1::PredictRequest req;
         *req.mutable_assignment() = a;
         grpc::ClientContext ctx;
         ctx.set_deadline(std::chrono::system_clock::now() - std::chrono::milliseconds(1));
         v1::PredictResponse resp;
         return stub.Predict(&ctx, req, &resp);
       }},
  };
}

// Request bodies that are not valid messages, sent as raw bytes to each method.
struct BadBody {
  std::string name;
  std::string bytes;
  std::string message;    // for PredictRequest and RankRequest; "" where the body parses
  bool model_info_fails;  // ModelInfoRequest has no fields: only wire-level damage fails it
};

std::vector<BadBody> BadBodies(const v1::Assignment& valid) {
  v1::PredictRequest whole;
  *whole.mutable_assignment() = valid;
  const std::string encoded = whole.SerializeAsString();
  using namespace std::string_literals;
  return {
      {"random bytes", "\x00\xff\x13\x77\x01\x02"s, "could not parse the request as astroconv.v1.",
       true},
      {"a truncated message", encoded.substr(0, encoded.size() / 2),
       "could not parse the request as astroconv.v1.", true},
      {"a wire type that does not exist (7)", "\x0f\x01"s,
       "could not parse the request as astroconv.v1.", true},
      // Field 1 as a varint is an unknown field to protobuf: the message parses, without it.
      {"a wrong wire type for field 1", "\x08\x01"s, "", false},
      {"an over-long varint", "\x18"s + std::string(10, '\xff') + "\x01"s,
       "could not parse the request as astroconv.v1.", true},
      {"a length past the end", "\x0a\x7f\x01\x02\x03"s,
       "could not parse the request as astroconv.v1.", true},
      // Field 1 (the assignment, or the first candidate) with a label of bytes ff fe.
      {"a label that is not UTF-8", "\x0a\x04\x12\x02\xff\xfe"s,
       "'astroconv.v1.Assignment.label' contains invalid UTF-8", false},
  };
}

grpc::Status RawCall(grpc::GenericStub& generic, const std::string& method,
                     const std::string& bytes) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  grpc::Slice slice(bytes);
  grpc::ByteBuffer request(&slice, 1), response;
  grpc::Status status;
  std::atomic<bool> done{false};
  generic.UnaryCall(&ctx, "/astroconv.v1.ConvergencePredictor/" + method, grpc::StubOptions(),
                    &request, &response, [&](grpc::Status s) {
                      status = s;
                      done = true;
                    });
  while (!done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return status;
}

// The value of astroconv_requests_total{method, code} (0 when absent).
double RequestsCounted(server::Metrics& metrics, const std::string& method,
                       const std::string& code) {
  for (const prometheus::MetricFamily& f : metrics.registry()->Collect()) {
    if (f.name != "astroconv_requests_total") continue;
    for (const prometheus::ClientMetric& m : f.metric) {
      std::string got_method, got_code;
      for (const prometheus::ClientMetric::Label& l : m.label) {
        if (l.name == "method") got_method = l.value;
        if (l.name == "code") got_code = l.value;
      }
      if (got_method == method && got_code == code) return m.counter.value;
    }
  }
  return 0.0;
}

// Waits up to 10 s for astroconv_requests_total{method, code} to reach `want`; true when it is
// exactly `want` then.
bool CountReaches(server::Metrics& metrics, const std::string& method, const std::string& code,
                  double want) {
  for (int k = 0; k < 1000 && RequestsCounted(metrics, method, code) < want; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return RequestsCounted(metrics, method, code) == want;
}

// Issue 11 §3: gRPC 1.51's callback handler answered such bodies UNIMPLEMENTED with no message.
void RunBadBodies(ConvergenceServer& s, const std::shared_ptr<grpc::Channel>& channel,
                  const v1::Assignment& valid, const char* how) {
  grpc::GenericStub generic(channel);
  // The calls before were answered; let gRPC finish with them so that their counts are in.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  for (const BadBody& b : BadBodies(valid)) {
    for (const std::string method : {"Predict", "RankAssignments"}) {
      const double before = RequestsCounted(s.metrics(), method, "INVALID_ARGUMENT");
      const grpc::Status st = RawCall(generic, method, b.bytes);
      EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
          << how << ": " << method << ", " << b.name << ": " << st.error_message();
      EXPECT_NE(st.error_message().find(b.message), std::string::npos)
          << how << ": " << method << ", " << b.name << ": " << st.error_message();
      if (b.message.find("could not parse") == 0) {
        const std::string type = method == "Predict" ? "PredictRequest" : "RankRequest";
        EXPECT_NE(st.error_message().find(type), std::string::npos) << st.error_message();
      }
      // Counted when gRPC is done with the call, which may be just after the client has its status.
      EXPECT_TRUE(CountReaches(s.metrics(), method, "INVALID_ARGUMENT", before + 1))
          << how << ": " << method << ", " << b.name;
    }
    const grpc::Status info = RawCall(generic, "GetModelInfo", b.bytes);
    if (b.model_info_fails) {
      EXPECT_EQ(info.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << how << ": " << b.name;
      EXPECT_NE(
          info.error_message().find("could not parse the request as astroconv.v1.ModelInfoRequest"),
          std::string::npos)
          << info.error_message();
    } else {
      EXPECT_TRUE(info.ok()) << how << ": " << b.name << ": " << info.error_message();
    }
  }
}

// Runs the table against `channel`.
void RunTable(const std::shared_ptr<grpc::Channel>& channel, const v1::Assignment& valid,
              const char* how) {
  auto stub = v1::ConvergencePredictor::NewStub(channel);
  const std::vector<BadCall> table = BadCalls();
  ASSERT_GE(table.size(), 30u);
  for (const BadCall& b : table) {
    const grpc::Status s = b.call(*stub, valid);
    EXPECT_EQ(s.error_code(), b.code) << how << ": " << b.name << ": " << s.error_message();
    EXPECT_NE(s.error_message().find(b.message), std::string::npos)
        << how << ": " << b.name << ": " << s.error_message();
  }
  // A real unknown method, through the generic stub.
  grpc::GenericStub generic(channel);
  grpc::ClientContext ctx;
  grpc::Slice empty("");
  grpc::ByteBuffer request(&empty, 1), response;
  grpc::Status status;
  std::atomic<bool> done{false};
  generic.UnaryCall(&ctx, "/astroconv.v1.ConvergencePredictor/Nope", grpc::StubOptions(), &request,
                    &response, [&](grpc::Status s) {
                      status = s;
                      done = true;
                    });
  while (!done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNIMPLEMENTED) << how;
  // And the server is still up and right.
  v1::PredictRequest ok;
  *ok.mutable_assignment() = valid;
  EXPECT_TRUE(CallPredict(*stub, ok).ok()) << how;
}

// busy() counts the tasks queued and running, the one asking included: the service gives a
// query its helper core only while busy() is 1.
TEST(WorkerPool, BusyCountsQueuedAndRunningTasks) {
  WorkerPool pool(1, 8);
  EXPECT_EQ(pool.busy(), 0);
  std::atomic<bool> release{false};
  std::atomic<int> seen{-1};
  ASSERT_TRUE(pool.TrySubmit([&] {
    while (!release.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }));
  ASSERT_TRUE(pool.TrySubmit([&] { seen = pool.busy(); }));
  EXPECT_EQ(pool.busy(), 2);
  release = true;
  pool.Stop();
  EXPECT_EQ(seen.load(), 1);  // the second task, alone by then
  EXPECT_EQ(pool.busy(), 0);
}

TEST_F(ServerTest, BadRequestsGetClearErrorsOverLoopbackAndInProcess) {
  ServerOptions o;
  o.max_candidates = 8;
  o.max_message_bytes = 64 * 1024;
  auto s = Start(*gen_a_, o);
  ASSERT_NE(s, nullptr);
  const v1::Assignment valid = ValidAssignment(*s, 5);
  RunTable(Loopback(*s), valid, "loopback");
  RunTable(s->InProcessChannel(), valid, "in-process");
  RunBadBodies(*s, Loopback(*s), valid, "loopback");
  RunBadBodies(*s, s->InProcessChannel(), valid, "in-process");
}

// Issue 11 §5: the default message limit is the largest legitimate request: one of those passes,
// and the computed bound is the encoded size of the widest request the rules allow.
// Issue 16 §2: a bundle that names its robots answers by positioner id and takes a kaiju-style
// configuration (converted by the kinematics; offline robots left out of the rate).
TEST_F(ServerTest, NamedBundlesTakePositionerIdsAndConfigurations) {
  auto s = Start(*named_);
  ASSERT_NE(s, nullptr);
  auto stub = v1::ConvergencePredictor::NewStub(Loopback(*s));
  v1::ModelInfo info;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->GetModelInfo(&ctx, v1::ModelInfoRequest(), &info).ok());
  }
  ASSERT_EQ(info.bases_size(), kRobots);
  EXPECT_EQ(info.bases(5).positioner_id(), 2005);
  EXPECT_EQ(info.bases(5).hole_id(), "H5");
  EXPECT_EQ(info.collision_buffer_mm(), 2.0);
  EXPECT_EQ(info.alpha_arm_mm(), 7.4);
  EXPECT_EQ(info.beta_arm_mm(), 15.0);

  auto predict = [&](const v1::PredictRequest& req, v1::PredictResponse* resp) {
    grpc::ClientContext ctx;
    return stub->Predict(&ctx, req, resp);
  };
  v1::PredictRequest by_id;
  *by_id.mutable_assignment() = ValidAssignment(*s, 5);
  v1::PredictResponse want;
  ASSERT_TRUE(predict(by_id, &want).ok());
  ASSERT_EQ(want.robots_size(), kRobots);
  EXPECT_EQ(want.robots(7).positioner_id(), 2007);
  EXPECT_EQ(want.robots(7).hole_id(), "H7");

  v1::PredictRequest by_positioner = by_id;
  for (v1::RobotTarget& t : *by_positioner.mutable_assignment()->mutable_targets()) {
    t.set_positioner_id(2000 + t.robot_id());
    t.set_robot_id(0);
  }
  v1::PredictResponse got;
  ASSERT_TRUE(predict(by_positioner, &got).ok());
  for (int i = 0; i < kRobots; ++i)
    EXPECT_EQ(got.robots(i).decision_value(), want.robots(i).decision_value()) << i;

  // The same targets as joint angles: the server's kinematics give them back.
  const std::vector<Vec2> bases = s->model()->rules.bases;
  v1::PredictRequest configured;
  v1::Configuration* c = configured.mutable_configuration();
  c->set_collision_buffer_mm(2.0);
  for (const v1::RobotTarget& t : by_id.assignment().targets()) {
    const Pose pose = *InverseKinematics(ArmLengths{}, bases[static_cast<size_t>(t.robot_id())],
                                         {t.x_mm(), t.y_mm()}, Parity::kClockwise);
    v1::RobotConfiguration* r = c->add_robots();
    r->set_positioner_id(2000 + t.robot_id());
    r->set_alpha_deg(pose.alpha_deg);
    r->set_beta_deg(pose.beta_deg);
    r->set_dest_beta_deg(180.0);
  }
  ASSERT_TRUE(predict(configured, &got).ok());
  for (const v1::RobotTarget& t : by_id.assignment().targets()) {
    const v1::RobotPrediction& p = got.robots(t.robot_id());
    EXPECT_NEAR(p.x_mm(), t.x_mm(), 1e-9);
    EXPECT_NEAR(p.y_mm(), t.y_mm(), 1e-9);
    EXPECT_NEAR(p.probability(), want.robots(t.robot_id()).probability(), 1e-6);
  }
  EXPECT_EQ(got.robots_total(), kRobots);

  // Robot 3 offline: reported, but out of the rate and the counts.
  for (v1::RobotConfiguration& r : *c->mutable_robots())
    if (r.positioner_id() == 2003) r.set_is_offline(true);
  ASSERT_TRUE(predict(configured, &got).ok());
  EXPECT_TRUE(got.robots(3).offline());
  EXPECT_FALSE(got.robots(4).offline());
  EXPECT_EQ(got.robots_total(), kRobots - 1);
  double sum = 0.0;
  for (const v1::RobotPrediction& p : got.robots())
    if (!p.offline()) sum += p.probability();
  EXPECT_NEAR(got.predicted_convergence_rate(), sum / (kRobots - 1), 1e-12);

  c->set_collision_buffer_mm(2.5);
  grpc::Status bad = predict(configured, &got);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(bad.error_message().find("trained with a collision buffer of 2 mm"), std::string::npos)
      << bad.error_message();
  *configured.mutable_assignment() = by_id.assignment();
  bad = predict(configured, &got);
  EXPECT_EQ(bad.error_message(), "give an assignment or a configuration, not both");
  // Rank takes no offline robots.
  v1::RankRequest rank;
  *rank.add_candidates() = by_id.assignment();
  rank.mutable_candidates(0)->mutable_targets(0)->set_offline(true);
  v1::RankResponse ranked;
  grpc::ClientContext ctx;
  bad = stub->RankAssignments(&ctx, rank, &ranked);
  EXPECT_NE(bad.error_message().find("offline robots are taken by Predict only"), std::string::npos)
      << bad.error_message();
}

TEST_F(ServerTest, TheDefaultMessageLimitTakesTheLargestLegitimateRequest) {
  ServerOptions o;
  o.max_candidates = 8;
  auto s = Start(*gen_a_, o);
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->options().max_message_bytes, server::DefaultMessageLimit(kRobots, 8));
  EXPECT_EQ(server::DefaultMessageLimit(kRobots, 8),
            server::MaxLegitimateRequestBytes(kRobots, 8) + 4096);
  // 487 robots, 1024 candidates: ~13.2 MB (docs/SERVING.md).
  EXPECT_GT(server::MaxLegitimateRequestBytes(487, 1024), 12'500'000);
  EXPECT_LT(server::MaxLegitimateRequestBytes(487, 1024), 13'500'000);
  v1::RankRequest widest;
  widest.set_min_convergence_rate(0.25);
  widest.set_top_k(2147483647);
  for (int c = 0; c < 8; ++c) {
    v1::Assignment* a = widest.add_candidates();
    *a = ValidAssignment(*s, 20 + static_cast<std::uint64_t>(c));
    a->set_label(std::string(server::kMaxLabelBytes, 'z'));
  }
  EXPECT_LE(static_cast<long long>(widest.ByteSizeLong()),
            server::MaxLegitimateRequestBytes(kRobots, 8));
  auto stub = v1::ConvergencePredictor::NewStub(Loopback(*s));
  EXPECT_TRUE(CallRank(*stub, widest).ok());
}

// Issue 11 §4: a call whose deadline passes while it waits for an evaluator thread is not
// evaluated, and is counted as its caller saw it: DEADLINE_EXCEEDED (it was counted CANCELLED,
// and one that expired during its evaluation OK). The service is run here on a pool the test
// holds busy, so that every call expires in the queue.
TEST_F(ServerTest, CallsThatExpireInTheQueueAreCountedAsTheirCallersSawThem) {
  server::Metrics metrics;
  server::ModelStore store;
  store.Set(*server::LoadServedModel(*gen_a_, 8, 1));
  WorkerPool pool(1, 64);
  server::ConvergenceService service(store, pool, &metrics);
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> srv = builder.BuildAndStart();
  ASSERT_NE(port, 0);
  auto stub = v1::ConvergencePredictor::NewStub(
      grpc::CreateChannel("127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials()));
  v1::PredictRequest req;
  *req.mutable_assignment() = *client::RandomAssignment(server::ModelInfoOf(*store.Get()), 7);
  ASSERT_TRUE(CallPredict(*stub, req).ok());
  std::atomic<bool> release{false};
  ASSERT_TRUE(pool.TrySubmit([&] {
    while (!release.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }));
  constexpr int kCalls = 12;
  int seen_deadline = 0;
  for (int k = 0; k < kCalls; ++k) {
    const grpc::Status st = CallPredict(*stub, req, std::chrono::milliseconds(30));
    if (st.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED) ++seen_deadline;
  }
  EXPECT_EQ(seen_deadline, kCalls);
  // The server's deadline of a call is its client's plus the transit time: let the last one
  // pass there too before the queue moves (a call cancelled by its client before the server's
  // own deadline passes counts CANCELLED; docs/SERVING.md).
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  release = true;
  EXPECT_TRUE(CountReaches(metrics, "Predict", "DEADLINE_EXCEEDED", kCalls))
      << RequestsCounted(metrics, "Predict", "DEADLINE_EXCEEDED") << " counted DEADLINE_EXCEEDED, "
      << RequestsCounted(metrics, "Predict", "CANCELLED") << " CANCELLED";
  for (int k = 0; k < 1000 && (service.in_flight() > 0 || pool.busy() > 0); ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(service.in_flight(), 0);
  EXPECT_EQ(RequestsCounted(metrics, "Predict", "OK"), 1.0);
  EXPECT_EQ(RequestsCounted(metrics, "Predict", "CANCELLED"), 0.0);
  srv->Shutdown(std::chrono::system_clock::now());
  pool.Stop();
}

// Issue 11 §6: with an idle client connection open, shutdown waited for the whole grace period.
TEST_F(ServerTest, ShutdownWithAnIdleConnectionOpenIsPrompt) {
  auto s = Start(*gen_a_);
  ASSERT_NE(s, nullptr);
  auto channel = Loopback(*s);
  auto stub = v1::ConvergencePredictor::NewStub(channel);
  v1::PredictRequest req;
  *req.mutable_assignment() = ValidAssignment(*s, 8);
  ASSERT_TRUE(CallPredict(*stub, req).ok());  // the connection is up, and stays open, idle
  const auto start = std::chrono::steady_clock::now();
  s->Shutdown(10.0);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 2.0) << "the grace period is 10 s";
  EXPECT_FALSE(CallPredict(*stub, req, std::chrono::milliseconds(500)).ok());
}

TEST_F(ServerTest, ConstrainedBundleRules) {
  auto s = Start(*cons_);
  ASSERT_NE(s, nullptr);
  auto stub = v1::ConvergencePredictor::NewStub(Loopback(*s));
  v1::PredictRequest req;
  *req.mutable_assignment() = ValidAssignment(*s, 9);
  EXPECT_TRUE(CallPredict(*stub, req).ok());  // parity unspecified: the bundle's
  req.mutable_assignment()->mutable_targets(2)->set_parity(v1::PARITY_CLOCKWISE);
  EXPECT_TRUE(CallPredict(*stub, req).ok());
  req.mutable_assignment()->mutable_targets(2)->set_parity(v1::PARITY_COUNTER_CLOCKWISE);
  const grpc::Status bad = CallPredict(*stub, req);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(bad.error_message().find("trained with PARITY_CLOCKWISE"), std::string::npos)
      << bad.error_message();
}

TEST_F(ServerTest, AnswersMatchTheBundleAndRankOrdersBestFirst) {
  auto s = Start(*gen_a_);
  ASSERT_NE(s, nullptr);
  auto stub = v1::ConvergencePredictor::NewStub(Loopback(*s));
  const auto bundle = ModelBundle::Load(*gen_a_);
  v1::RankRequest rank;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    v1::PredictRequest req;
    *req.mutable_assignment() = ValidAssignment(*s, seed);
    req.set_min_convergence_rate(0.5);
    grpc::ClientContext ctx;
    v1::PredictResponse resp;
    ASSERT_TRUE(stub->Predict(&ctx, req, &resp).ok());
    ASSERT_EQ(resp.robots_size(), kRobots);
    std::vector<Vec2> t(kRobots);
    std::vector<Parity> p(kRobots);
    for (const auto& x : req.assignment().targets()) {
      t[static_cast<size_t>(x.robot_id())] = {x.x_mm(), x.y_mm()};
      p[static_cast<size_t>(x.robot_id())] =
          x.parity() == v1::PARITY_CLOCKWISE ? Parity::kClockwise : Parity::kCounterClockwise;
    }
    double sum = 0;
    for (int i = 0; i < kRobots; ++i) {
      const double reference = bundle->Decision(i, t.data(), p.data());
      // The fast evaluator's tolerance (core/eval/fast_evaluator.h;
      // tests/core/eval/evaluator_test.cc).
      EXPECT_NEAR(resp.robots(i).decision_value(), reference,
                  1e-5 * std::max(1.0, std::abs(reference)));
      EXPECT_EQ(resp.robots(i).converges(), resp.robots(i).decision_value() > 0);
      sum += resp.robots(i).probability();
    }
    EXPECT_NEAR(resp.predicted_convergence_rate(), sum / kRobots, 1e-12);
    EXPECT_EQ(resp.meets_threshold(), resp.predicted_convergence_rate() >= 0.5);
    EXPECT_EQ(resp.bundle().bundle_id(), bundle->checksum());
    *rank.add_candidates() = req.assignment();
  }
  rank.set_top_k(4);
  grpc::ClientContext ctx;
  v1::RankResponse ranked;
  ASSERT_TRUE(stub->RankAssignments(&ctx, rank, &ranked).ok());
  ASSERT_EQ(ranked.ranked_size(), 4);
  EXPECT_EQ(ranked.candidates(), 6);
  for (int k = 1; k < ranked.ranked_size(); ++k) {
    EXPECT_GE(ranked.ranked(k - 1).predicted_convergence_rate(),
              ranked.ranked(k).predicted_convergence_rate());
  }
  grpc::ClientContext ictx;
  v1::ModelInfo info;
  ASSERT_TRUE(stub->GetModelInfo(&ictx, v1::ModelInfoRequest(), &info).ok());
  EXPECT_EQ(info.robots(), kRobots);
  EXPECT_EQ(info.scenario(), "generalized");
  EXPECT_EQ(info.command(), "server_test");
}

// OptimizeAssignment (issue 13 §4): the answer keeps every static rule, raises the objective,
// is the offline optimizer's for the same seed and move budget; bad requests get
// INVALID_ARGUMENT or RESOURCE_EXHAUSTED naming what is wrong.
v1::OptimizeRequest FieldRequest(const Field& field) {
  v1::OptimizeRequest req;
  for (const FieldTarget& t : field.targets()) {
    v1::FieldTarget* f = req.add_field();
    f->set_target_id(t.id);
    f->set_x_mm(t.position.x);
    f->set_y_mm(t.position.y);
    f->set_priority(t.priority);
  }
  return req;
}

grpc::Status CallOptimize(v1::ConvergencePredictor::Stub& stub, const v1::OptimizeRequest& req,
                          v1::OptimizeResponse* resp) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  return stub.OptimizeAssignment(&ctx, req, resp);
}

TEST_F(ServerTest, OptimizeAssignmentKeepsTheRulesAndEqualsTheOfflineOptimizer) {
  for (const std::string* bundle_path : {cons_, gen_a_}) {
    ServerOptions o;
    o.max_field_targets = 100;
    auto s = Start(*bundle_path, o);
    ASSERT_NE(s, nullptr);
    auto stub = v1::ConvergencePredictor::NewStub(Loopback(*s));
    const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
    const Field field = *Field::Generate(plane, ArmLengths{}, FieldOptions{}, 3);
    v1::OptimizeRequest req = FieldRequest(field);
    req.set_budget_ms(10000);
    req.set_max_moves(300);
    req.set_seed(4);
    v1::OptimizeResponse a, b;
    ASSERT_TRUE(CallOptimize(*stub, req, &a).ok());
    ASSERT_TRUE(CallOptimize(*stub, req, &b).ok());
    EXPECT_EQ(a.moves_tried(), 300);
    EXPECT_GE(a.objective_after(), a.objective_before());
    EXPECT_GT(a.baseline_ms(), 0.0);
    EXPECT_EQ(a.assignment().robots_size(), kRobots);
    for (int k = 0; k < a.per_priority_before_size(); ++k)
      EXPECT_GE(a.per_priority_after(k), a.per_priority_before(k));
    // The same seed and moves: the same assignment.
    ASSERT_EQ(a.assignment().robots_size(), b.assignment().robots_size());
    for (int i = 0; i < kRobots; ++i) {
      EXPECT_EQ(a.assignment().robots(i).x_mm(), b.assignment().robots(i).x_mm());
      EXPECT_EQ(a.assignment().robots(i).target_id(), b.assignment().robots(i).target_id());
    }
    // Every rule, checked by the core's own check.
    const auto bundle = std::make_shared<const ModelBundle>(*ModelBundle::Load(*bundle_path));
    const PlanGeometry geo(plane, ArmLengths{}, CollisionModel{});
    PlannedAssignment got;
    for (const v1::PlannedRobot& r : a.assignment().robots()) {
      got.target.push_back(kSky);
      for (size_t k = 0; k < field.targets().size(); ++k)
        if (r.has_target_id() && field.targets()[k].id == r.target_id())
          got.target.back() = static_cast<int>(k);
      got.position.push_back({r.x_mm(), r.y_mm()});
      got.parity.push_back(r.parity() == v1::PARITY_CLOCKWISE ? Parity::kClockwise
                                                              : Parity::kCounterClockwise);
    }
    EXPECT_TRUE(geo.Check(got, field).ok()) << geo.Check(got, field);
    // From that answer as the initial assignment, the offline optimizer gives what the server
    // gives.
    v1::OptimizeRequest again = req;
    *again.mutable_initial() = a.assignment();
    v1::OptimizeResponse c;
    ASSERT_TRUE(CallOptimize(*stub, again, &c).ok());
    auto evaluator = FastEvaluator::Create(bundle);
    ASSERT_TRUE(evaluator.ok());
    const AssignmentOptimizer offline(**evaluator, field, geo,
                                      bundle->info().scenario == Scenario::kGeneralized);
    OptimizerOptions oo;
    oo.seed = 4;
    oo.max_moves = 300;
    oo.budget_ms = 10000;
    auto r = offline.Optimize(got, oo);
    ASSERT_TRUE(r.ok());
    EXPECT_DOUBLE_EQ(c.objective_before(), r->objective_before);
    EXPECT_DOUBLE_EQ(c.objective_after(), r->objective_after);
    for (int i = 0; i < kRobots; ++i)
      EXPECT_EQ(c.assignment().robots(i).x_mm(), r->assignment.position[static_cast<size_t>(i)].x);

    // Repair: changes among the deadlocked robots only.
    v1::OptimizeRequest rep = req;
    *rep.mutable_initial() = a.assignment();
    rep.set_mode(v1::OPTIMIZE_MODE_REPAIR);
    rep.add_deadlocked_robots(0);
    rep.add_deadlocked_robots(5);
    v1::OptimizeResponse fixed;
    ASSERT_TRUE(CallOptimize(*stub, rep, &fixed).ok());
    ASSERT_EQ(fixed.changes_size(), 1);
    EXPECT_TRUE(fixed.changes(0).robot_id() == 0 || fixed.changes(0).robot_id() == 5);

    // Bad requests.
    struct Bad {
      std::string name;
      grpc::StatusCode code;
      std::string message;
      std::function<void(v1::OptimizeRequest&)> edit;
    };
    const std::vector<Bad> bad = {
        {"empty field", grpc::StatusCode::INVALID_ARGUMENT, "field: empty",
         [](v1::OptimizeRequest& q) { q.clear_field(); }},
        {"duplicate target", grpc::StatusCode::INVALID_ARGUMENT, "is given twice",
         [](v1::OptimizeRequest& q) { *q.add_field() = q.field(0); }},
        {"priority 0", grpc::StatusCode::INVALID_ARGUMENT, "priority: 0",
         [](v1::OptimizeRequest& q) { q.mutable_field(2)->set_priority(0); }},
        {"budget 0", grpc::StatusCode::INVALID_ARGUMENT, "budget_ms: 0",
         [](v1::OptimizeRequest& q) { q.set_budget_ms(0); }},
        {"huge field", grpc::StatusCode::RESOURCE_EXHAUSTED, "at most 100",
         [](v1::OptimizeRequest& q) {
           for (int k = 0; k < 100; ++k) {
             v1::FieldTarget* t = q.add_field();
             t->set_target_id(1000 + k);
             t->set_x_mm(1.0);
             t->set_y_mm(1.0);
             t->set_priority(1);
           }
         }},
        {"unreachable initial target", grpc::StatusCode::INVALID_ARGUMENT,
         "initial.targets[1] (robot 1): target",
         [&](v1::OptimizeRequest& q) {
           *q.mutable_initial() = a.assignment();
           q.mutable_initial()->mutable_robots(1)->set_x_mm(500.0);
         }},
        {"initial target not in the field", grpc::StatusCode::INVALID_ARGUMENT,
         "target_id: 424242 is not in the field",
         [&](v1::OptimizeRequest& q) {
           *q.mutable_initial() = a.assignment();
           for (auto& robot : *q.mutable_initial()->mutable_robots())
             if (robot.has_target_id()) {
               robot.set_target_id(424242);
               break;
             }
         }},
        {"initial robot missing", grpc::StatusCode::INVALID_ARGUMENT, "missing",
         [&](v1::OptimizeRequest& q) {
           *q.mutable_initial() = a.assignment();
           q.mutable_initial()->mutable_robots()->RemoveLast();
         }},
        {"repair without deadlocked robots", grpc::StatusCode::INVALID_ARGUMENT,
         "deadlocked_robots: empty",
         [&](v1::OptimizeRequest& q) {
           *q.mutable_initial() = a.assignment();
           q.set_mode(v1::OPTIMIZE_MODE_REPAIR);
         }},
        {"repair of an unknown robot", grpc::StatusCode::INVALID_ARGUMENT, "unknown robot 99",
         [&](v1::OptimizeRequest& q) {
           *q.mutable_initial() = a.assignment();
           q.set_mode(v1::OPTIMIZE_MODE_REPAIR);
           q.add_deadlocked_robots(99);
         }},
        {"bad mode", grpc::StatusCode::INVALID_ARGUMENT, "mode: invalid value 9",
         [](v1::OptimizeRequest& q) { q.set_mode(static_cast<v1::OptimizeMode>(9)); }},
    };
    for (const Bad& x : bad) {
      v1::OptimizeRequest q = req;
      x.edit(q);
      v1::OptimizeResponse resp;
      const grpc::Status st = CallOptimize(*stub, q, &resp);
      EXPECT_EQ(st.error_code(), x.code) << x.name << ": " << st.error_message();
      EXPECT_NE(st.error_message().find(x.message), std::string::npos)
          << x.name << ": " << st.error_message();
    }
  }
}

// Reloads (alternating two bundles) while 4 clients call without pause: no call may fail, and
// every answer names one of the two bundles.
TEST_F(ServerTest, HotReloadUnderLoadFailsNoCall) {
  const std::string live = *dir_ + "/live.bundle";
  std::filesystem::copy_file(*gen_a_, live, std::filesystem::copy_options::overwrite_existing);
  auto s = Start(live);
  ASSERT_NE(s, nullptr);
  const std::string id_a = ModelBundle::Load(*gen_a_)->checksum(),
                    id_b = ModelBundle::Load(*gen_b_)->checksum();
  ASSERT_NE(id_a, id_b);
  const v1::Assignment valid = ValidAssignment(*s, 3);
  std::atomic<bool> stop{false};
  std::atomic<int> calls{0}, failures{0}, unknown_ids{0}, seen_b{0};
  std::vector<std::thread> clients;
  for (int c = 0; c < 4; ++c) {
    clients.emplace_back([&] {
      auto stub = v1::ConvergencePredictor::NewStub(Loopback(*s));
      v1::PredictRequest req;
      *req.mutable_assignment() = valid;
      while (!stop) {
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
        v1::PredictResponse resp;
        const grpc::Status st = stub->Predict(&ctx, req, &resp);
        ++calls;
        if (!st.ok()) ++failures;
        if (st.ok() && resp.bundle().bundle_id() != id_a && resp.bundle().bundle_id() != id_b)
          ++unknown_ids;
        if (st.ok() && resp.bundle().bundle_id() == id_b) ++seen_b;
      }
    });
  }
  for (int k = 0; k < 10; ++k) {
    // At least 5 calls between reloads, however slow the machine (or ThreadSanitizer) is.
    for (int wait = 0; wait < 1000 && calls.load() < 5 * (k + 1); ++wait) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    // Replace the file atomically (as `astroconv train` does), then reload.
    std::filesystem::copy_file(k % 2 == 0 ? *gen_b_ : *gen_a_, live + ".tmp",
                               std::filesystem::copy_options::overwrite_existing);
    std::filesystem::rename(live + ".tmp", live);
    if (k < 5) {
      EXPECT_TRUE(s->Reload("test").ok());
    } else {
      EXPECT_TRUE(s->ReloadIfChanged());  // the file watch's path
    }
    EXPECT_EQ(s->model()->ref.bundle_id(), k % 2 == 0 ? id_b : id_a);
  }
  stop = true;
  for (auto& t : clients) t.join();
  EXPECT_GT(calls.load(), 40);
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(unknown_ids.load(), 0);
  EXPECT_GT(seen_b.load(), 0);
}

TEST_F(ServerTest, CorruptBundleOnReloadKeepsTheOldOneServing) {
  const std::string live = *dir_ + "/live2.bundle";
  std::filesystem::copy_file(*gen_a_, live, std::filesystem::copy_options::overwrite_existing);
  auto s = Start(live);
  ASSERT_NE(s, nullptr);
  const std::string old_id = s->model()->ref.bundle_id();
  {
    std::fstream f(live, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(200);
    f.put('\x7f');
  }
  const absl::Status st = s->Reload("test");
  EXPECT_EQ(st.code(), absl::StatusCode::kDataLoss) << st;
  EXPECT_EQ(s->model()->ref.bundle_id(), old_id);
  std::filesystem::resize_file(live, 1000);  // truncated
  EXPECT_FALSE(s->Reload("test").ok());
  std::filesystem::remove(live);  // gone: the watch keeps serving, Reload reports it
  EXPECT_FALSE(s->ReloadIfChanged());
  EXPECT_EQ(s->Reload("test").code(), absl::StatusCode::kNotFound);
  auto stub = v1::ConvergencePredictor::NewStub(Loopback(*s));
  v1::PredictRequest req;
  *req.mutable_assignment() = ValidAssignment(*s, 4);
  grpc::ClientContext ctx;
  v1::PredictResponse resp;
  ASSERT_TRUE(stub->Predict(&ctx, req, &resp).ok());
  EXPECT_EQ(resp.bundle().bundle_id(), old_id);
}

TEST_F(ServerTest, HealthServingThenNotServingOnShutdown) {
  auto s = Start(*gen_a_);
  ASSERT_NE(s, nullptr);
  auto channel = Loopback(*s);
  auto health = grpc::health::v1::Health::NewStub(channel);
  for (const std::string service : {"", "astroconv.v1.ConvergencePredictor"}) {
    grpc::ClientContext ctx;
    grpc::health::v1::HealthCheckRequest req;
    req.set_service(service);
    grpc::health::v1::HealthCheckResponse resp;
    ASSERT_TRUE(health->Check(&ctx, req, &resp).ok());
    EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING);
  }
  grpc::ClientContext ctx;
  grpc::health::v1::HealthCheckRequest req;
  req.set_service("no.such.Service");
  grpc::health::v1::HealthCheckResponse resp;
  EXPECT_EQ(health->Check(&ctx, req, &resp).error_code(), grpc::StatusCode::NOT_FOUND);
  // Shut down while a call is in flight: it finishes; later calls are refused.
  auto stub = v1::ConvergencePredictor::NewStub(channel);
  v1::RankRequest rank;
  for (int k = 0; k < 200; ++k)
    *rank.add_candidates() = ValidAssignment(*s, 10 + static_cast<std::uint64_t>(k % 5));
  grpc::Status in_flight;
  std::thread t([&] {
    grpc::ClientContext c;
    v1::RankResponse r;
    in_flight = stub->RankAssignments(&c, rank, &r);
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  s->Shutdown(10.0);
  t.join();
  EXPECT_TRUE(in_flight.ok()) << in_flight.error_message();
  v1::PredictRequest after;
  *after.mutable_assignment() = rank.candidates(0);
  EXPECT_FALSE(CallPredict(*stub, after, std::chrono::milliseconds(500)).ok());
}

// Certificates made with openssl: a CA, a server certificate for localhost, a client
// certificate from the same CA, and one from another CA.
class TlsTest : public ServerTest {
 protected:
  static void SetUpTestSuite() {
    ServerTest::SetUpTestSuite();
    tls_ = new std::string(*dir_ + "/tls");
    std::filesystem::create_directories(*tls_);
    const std::string d = *tls_;
    const std::string script =
        "cd '" + d +
        "' && "
        "openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=test-ca -keyout ca.key -out "
        "ca.pem && "
        "openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=other-ca -keyout other.key "
        "-out other.pem && "
        "openssl req -newkey rsa:2048 -nodes -subj /CN=localhost -keyout server.key -out "
        "server.csr && "
        "printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\\n' > san.ext && "
        "openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 "
        "-extfile san.ext -out server.pem && "
        "openssl req -newkey rsa:2048 -nodes -subj /CN=planner -keyout client.key -out client.csr "
        "&& "
        "openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 -out "
        "client.pem && "
        "openssl req -newkey rsa:2048 -nodes -subj /CN=intruder -keyout bad.key -out bad.csr && "
        "openssl x509 -req -in bad.csr -CA other.pem -CAkey other.key -CAcreateserial -days 2 -out "
        "bad.pem";
    ok_ = std::system(("(" + script + ") >/dev/null 2>&1").c_str()) == 0;
  }
  static void TearDownTestSuite() {
    delete tls_;
    ServerTest::TearDownTestSuite();
  }
  grpc::StatusCode Call(int port, const client::ChannelOptions& base) {
    client::ChannelOptions o = base;
    o.target = "localhost:" + std::to_string(port);
    auto channel = client::MakeChannel(o);
    EXPECT_TRUE(channel.ok());
    auto stub = v1::ConvergencePredictor::NewStub(*channel);
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(3));
    v1::ModelInfo info;
    return stub->GetModelInfo(&ctx, v1::ModelInfoRequest(), &info).error_code();
  }
  static std::string* tls_;
  static bool ok_;
};
std::string* TlsTest::tls_ = nullptr;
bool TlsTest::ok_ = false;

TEST_F(TlsTest, TlsAcceptsVerifiedClientsAndRefusesOthers) {
  ASSERT_TRUE(ok_) << "openssl could not make the test certificates";
  const std::string d = *tls_;
  ServerOptions o;
  o.tls_cert = d + "/server.pem";
  o.tls_key = d + "/server.key";
  auto s = Start(*gen_a_, o);
  ASSERT_NE(s, nullptr);
  client::ChannelOptions good;
  good.tls_ca = d + "/ca.pem";
  EXPECT_EQ(Call(s->port(), good), grpc::StatusCode::OK);
  client::ChannelOptions wrong_ca;
  wrong_ca.tls_ca = d + "/other.pem";
  EXPECT_EQ(Call(s->port(), wrong_ca), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(Call(s->port(), client::ChannelOptions{}), grpc::StatusCode::UNAVAILABLE);  // plaintext
}

TEST_F(TlsTest, MutualTlsRequiresAClientCertificateFromTheCa) {
  ASSERT_TRUE(ok_) << "openssl could not make the test certificates";
  const std::string d = *tls_;
  ServerOptions o;
  o.tls_cert = d + "/server.pem";
  o.tls_key = d + "/server.key";
  o.tls_client_ca = d + "/ca.pem";
  auto s = Start(*gen_a_, o);
  ASSERT_NE(s, nullptr);
  client::ChannelOptions with_cert;
  with_cert.tls_ca = d + "/ca.pem";
  with_cert.tls_cert = d + "/client.pem";
  with_cert.tls_key = d + "/client.key";
  EXPECT_EQ(Call(s->port(), with_cert), grpc::StatusCode::OK);
  client::ChannelOptions no_cert;
  no_cert.tls_ca = d + "/ca.pem";
  EXPECT_EQ(Call(s->port(), no_cert), grpc::StatusCode::UNAVAILABLE);
  client::ChannelOptions other_ca = with_cert;
  other_ca.tls_cert = d + "/bad.pem";
  other_ca.tls_key = d + "/bad.key";
  EXPECT_EQ(Call(s->port(), other_ca), grpc::StatusCode::UNAVAILABLE);
}

TEST_F(TlsTest, BadTlsOptionsAreRefusedAtStart) {
  ServerOptions o;
  o.models = *gen_a_;
  o.listen = "127.0.0.1:0";
  o.tls_cert = *tls_ + "/server.pem";  // no key
  EXPECT_EQ(ConvergenceServer::Start(o).status().code(), absl::StatusCode::kInvalidArgument);
  o.tls_key = *tls_ + "/missing.key";
  EXPECT_EQ(ConvergenceServer::Start(o).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace astroconv
