#include "client/client_lib.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/str_format.h"
#include "core/base/csv.h"
#include "core/base/random.h"
#include "core/plane/focal_plane.h"
#include "core/plane/robot.h"
#include "core/sim/target_sampler.h"
#include "google/protobuf/util/json_util.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "proto/parity.h"

namespace astroconv::client {
namespace {

absl::StatusOr<std::string> ReadAll(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrFormat("%s %s: cannot read", what, path));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

absl::Status JsonInto(const std::string& text, const std::string& path,
                      google::protobuf::Message* message) {
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  auto status = google::protobuf::util::JsonStringToMessage(text, message, options);
  if (!status.ok()) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: not a valid %s in JSON: %s", path,
                                                      message->GetDescriptor()->name(),
                                                      std::string(status.message())));
  }
  return absl::OkStatus();
}

// The CSV form, read with the project's table reader (as `dataset import` reads its rows);
// parity with the robot.h parser (0/1/cw/ccw; an empty field leaves it unspecified).
absl::StatusOr<v1::Assignment> ParseCsv(const std::string& path) {
  auto table = internal::ReadCsv(path);
  if (!table.ok()) return absl::InvalidArgumentError(table.status().message());
  auto id_col = table->Column("robot_id");
  auto x_col = table->Column("x_mm");
  auto y_col = table->Column("y_mm");
  for (const auto& c : {id_col, x_col, y_col}) {
    if (!c.ok())
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s (expected the header robot_id,x_mm,y_mm[,parity])", c.status().message()));
  }
  auto parity_col = table->Column("parity");
  v1::Assignment a;
  for (size_t row = 0; row < table->rows.size(); ++row) {
    auto id = table->Integer(row, *id_col);
    if (!id.ok()) return id.status();
    auto x = table->Number(row, *x_col);
    if (!x.ok()) return x.status();
    auto y = table->Number(row, *y_col);
    if (!y.ok()) return y.status();
    v1::RobotTarget* t = a.add_targets();
    t->set_robot_id(static_cast<int>(*id));
    t->set_x_mm(*x);
    t->set_y_mm(*y);
    if (parity_col.ok() && !table->rows[row][static_cast<size_t>(*parity_col)].empty()) {
      auto p = ParseParity(table->rows[row][static_cast<size_t>(*parity_col)]);
      if (!p.ok()) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "%s:%d: column 'parity': %s", path, table->line_numbers[row], p.status().message()));
      }
      t->set_parity(ToProtoParity(*p));
    }
  }
  return a;
}

}  // namespace

absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(const ChannelOptions& o) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(o.max_message_bytes);
  args.SetMaxSendMessageSize(o.max_message_bytes);
  if (!o.tls_server_name.empty()) args.SetSslTargetNameOverride(o.tls_server_name);
  args.SetInt("astroconv.connection_index", o.connection_index);
  std::shared_ptr<grpc::ChannelCredentials> creds;
  if (o.tls_ca.empty() && o.tls_cert.empty()) {
    creds = grpc::InsecureChannelCredentials();
  } else {
    if (o.tls_cert.empty() != o.tls_key.empty())
      return absl::InvalidArgumentError("--tls-cert and --tls-key go together");
    grpc::SslCredentialsOptions ssl;
    if (!o.tls_ca.empty()) {
      auto ca = ReadAll(o.tls_ca, "--tls-ca");
      if (!ca.ok()) return absl::InvalidArgumentError(ca.status().message());
      ssl.pem_root_certs = *ca;
    }
    if (!o.tls_cert.empty()) {
      auto cert = ReadAll(o.tls_cert, "--tls-cert");
      if (!cert.ok()) return absl::InvalidArgumentError(cert.status().message());
      auto key = ReadAll(o.tls_key, "--tls-key");
      if (!key.ok()) return absl::InvalidArgumentError(key.status().message());
      ssl.pem_cert_chain = *cert;
      ssl.pem_private_key = *key;
    }
    creds = grpc::SslCredentials(ssl);
  }
  return grpc::CreateCustomChannel(o.target, creds, args);
}

absl::StatusOr<v1::Assignment> ReadAssignmentFile(const std::string& path) {
  auto text = ReadAll(path, "assignment");
  if (!text.ok()) return text.status();
  const absl::string_view head = absl::StripLeadingAsciiWhitespace(*text);
  if (!head.empty() && head[0] == '{') {
    v1::Assignment a;
    if (auto s = JsonInto(*text, path, &a); !s.ok()) return s;
    return a;
  }
  return ParseCsv(path);
}

absl::StatusOr<v1::RankRequest> ReadCandidatesFile(const std::string& path) {
  auto text = ReadAll(path, "candidates");
  if (!text.ok()) return text.status();
  v1::RankRequest r;
  if (auto s = JsonInto(*text, path, &r); !s.ok()) return s;
  return r;
}

absl::StatusOr<v1::Assignment> RandomAssignment(const v1::ModelInfo& info, std::uint64_t seed) {
  std::vector<Vec2> bases;
  for (const v1::RobotBase& b : info.bases()) bases.push_back({b.x_mm(), b.y_mm()});
  auto plane = FocalPlane::FromBases(info.layout(), bases);
  if (!plane.ok()) return plane.status();
  SamplerOptions so;
  so.scenario = info.scenario() == "generalized" ? Scenario::kGeneralized : Scenario::kConstrained;
  so.constrained_parity = info.constrained_parity() == v1::PARITY_COUNTER_CLOCKWISE
                              ? Parity::kCounterClockwise
                              : Parity::kClockwise;
  const TargetSampler sampler(*plane, ArmLengths{}, CollisionModel{}, PoseGrid{}, so);
  Rng rng(RunSeed(seed, 0));
  auto drawn = sampler.Sample(rng);
  if (!drawn.ok()) return drawn.status();
  v1::Assignment a;
  a.set_label(absl::StrFormat("random-seed-%d", seed));
  for (size_t i = 0; i < drawn->targets.size(); ++i) {
    v1::RobotTarget* t = a.add_targets();
    t->set_robot_id(static_cast<int>(i));
    t->set_x_mm(drawn->targets[i].x);
    t->set_y_mm(drawn->targets[i].y);
    if (so.scenario == Scenario::kGeneralized) {
      t->set_parity(ToProtoParity(drawn->parity[i]));
    }
  }
  return a;
}

std::string ToJson(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  std::string out;
  (void)google::protobuf::util::MessageToJsonString(message, &out, options);
  return out;
}

absl::Status ReadFieldCsv(const std::string& path, v1::OptimizeRequest* request) {
  auto table = internal::ReadCsv(path);
  if (!table.ok()) return table.status();
  int cols[4];
  const char* names[4] = {"target_id", "x_mm", "y_mm", "priority"};
  for (int c = 0; c < 4; ++c) {
    auto col = table->Column(names[c]);
    if (!col.ok()) return col.status();
    cols[c] = *col;
  }
  for (size_t r = 0; r < table->rows.size(); ++r) {
    auto id = table->Integer(r, cols[0]);
    auto x = table->Number(r, cols[1]);
    auto y = table->Number(r, cols[2]);
    auto p = table->Integer(r, cols[3]);
    for (const absl::Status& s : {id.status(), x.status(), y.status(), p.status()})
      if (!s.ok()) return s;
    v1::FieldTarget* t = request->add_field();
    t->set_target_id(*id);
    t->set_x_mm(*x);
    t->set_y_mm(*y);
    t->set_priority(static_cast<std::int32_t>(std::clamp<long long>(*p, -1, 1 << 30)));
  }
  return absl::OkStatus();
}

absl::StatusOr<v1::PlannedAssignment> ReadPlannedCsv(const std::string& path) {
  auto table = internal::ReadCsv(path);
  if (!table.ok()) return table.status();
  auto rc = table->Column("robot_id");
  auto xc = table->Column("x_mm");
  auto yc = table->Column("y_mm");
  for (const absl::Status& s : {rc.status(), xc.status(), yc.status()})
    if (!s.ok()) return s;
  auto pc = table->Column("parity");
  auto tc = table->Column("target_id");
  v1::PlannedAssignment out;
  for (size_t r = 0; r < table->rows.size(); ++r) {
    auto id = table->Integer(r, *rc);
    auto x = table->Number(r, *xc);
    auto y = table->Number(r, *yc);
    for (const absl::Status& s : {id.status(), x.status(), y.status()})
      if (!s.ok()) return s;
    v1::PlannedRobot* robot = out.add_robots();
    robot->set_robot_id(static_cast<std::int32_t>(std::clamp<long long>(*id, -1, 1 << 30)));
    robot->set_x_mm(*x);
    robot->set_y_mm(*y);
    if (pc.ok()) {
      auto p = ParseParity(table->rows[r][static_cast<size_t>(*pc)]);
      if (!p.ok()) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "%s:%d: column 'parity': %s", path, table->line_numbers[r], p.status().message()));
      }
      robot->set_parity(ToProtoParity(*p));
    }
    if (tc.ok() && !table->rows[r][static_cast<size_t>(*tc)].empty()) {
      auto t = table->Integer(r, *tc);
      if (!t.ok()) return t.status();
      robot->set_target_id(*t);
    }
  }
  return out;
}

absl::Status ReadDeadlockedCsv(const std::string& path, v1::OptimizeRequest* request) {
  auto table = internal::ReadCsv(path);
  if (!table.ok()) return table.status();
  auto rc = table->Column("robot_id");
  if (!rc.ok()) return rc.status();
  auto cc = table->Column("converged");
  for (size_t r = 0; r < table->rows.size(); ++r) {
    auto id = table->Integer(r, *rc);
    if (!id.ok()) return id.status();
    if (cc.ok()) {
      auto c = table->Integer(r, *cc);
      if (!c.ok()) return c.status();
      if (*c != 0) continue;
    }
    request->add_deadlocked_robots(
        static_cast<std::int32_t>(std::clamp<long long>(*id, -1, 1 << 30)));
  }
  return absl::OkStatus();
}

absl::Status WritePlannedCsv(const std::string& path, const v1::PlannedAssignment& assignment) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return absl::PermissionDeniedError("cannot write " + path);
  std::fprintf(f, "robot_id,x_mm,y_mm,parity,target_id\n");
  for (const v1::PlannedRobot& r : assignment.robots()) {
    char x[32], y[32];
    *std::to_chars(x, x + sizeof(x) - 1, r.x_mm()).ptr = '\0';
    *std::to_chars(y, y + sizeof(y) - 1, r.y_mm()).ptr = '\0';
    std::fprintf(f, "%d,%s,%s,%d,", r.robot_id(), x, y,
                 r.parity() == v1::PARITY_COUNTER_CLOCKWISE ? 1 : 0);
    if (r.has_target_id()) std::fprintf(f, "%lld", static_cast<long long>(r.target_id()));
    std::fputc('\n', f);
  }
  if (std::fclose(f) != 0) return absl::DataLossError("writing " + path + " failed");
  return absl::OkStatus();
}

}  // namespace astroconv::client
