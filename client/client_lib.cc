#include "client/client_lib.h"

#include <fstream>
#include <sstream>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "core/focal_plane.h"
#include "core/random.h"
#include "core/target_sampler.h"
#include "google/protobuf/util/json_util.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"

namespace astroconv::client {
namespace {

absl::StatusOr<std::string> ReadAll(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrFormat("%s %s: cannot read", what, path));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

absl::Status JsonInto(const std::string& text, const std::string& path, google::protobuf::Message* message) {
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  auto status = google::protobuf::util::JsonStringToMessage(text, message, options);
  if (!status.ok()) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: not a valid %s in JSON: %s", path,
                                                      message->GetDescriptor()->name(), std::string(status.message())));
  }
  return absl::OkStatus();
}

absl::StatusOr<v1::Assignment> ParseCsv(const std::string& text, const std::string& path) {
  v1::Assignment a;
  int line_no = 0;
  bool header = false;
  bool has_parity = false;
  for (absl::string_view raw : absl::StrSplit(text, '\n')) {
    ++line_no;
    const std::string line(absl::StripAsciiWhitespace(raw));
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> cols = absl::StrSplit(line, ',');
    if (!header) {
      header = true;
      if (cols.size() < 3 || cols[0] != "robot_id" || cols[1] != "x_mm" || cols[2] != "y_mm" ||
          (cols.size() == 4 && cols[3] != "parity") || cols.size() > 4) {
        return absl::InvalidArgumentError(
            absl::StrFormat("%s:%d: expected the header robot_id,x_mm,y_mm[,parity]", path, line_no));
      }
      has_parity = cols.size() == 4;
      continue;
    }
    if (cols.size() != (has_parity ? 4u : 3u)) {
      return absl::InvalidArgumentError(absl::StrFormat("%s:%d: %d columns, expected %d", path, line_no, cols.size(),
                                                        has_parity ? 4 : 3));
    }
    int id = 0;
    double x = 0, y = 0;
    if (!absl::SimpleAtoi(cols[0], &id)) return absl::InvalidArgumentError(absl::StrFormat("%s:%d: robot_id '%s' is not an integer", path, line_no, cols[0]));
    if (!absl::SimpleAtod(cols[1], &x)) return absl::InvalidArgumentError(absl::StrFormat("%s:%d: x_mm '%s' is not a number", path, line_no, cols[1]));
    if (!absl::SimpleAtod(cols[2], &y)) return absl::InvalidArgumentError(absl::StrFormat("%s:%d: y_mm '%s' is not a number", path, line_no, cols[2]));
    v1::RobotTarget* t = a.add_targets();
    t->set_robot_id(id);
    t->set_x_mm(x);
    t->set_y_mm(y);
    if (has_parity) {
      const std::string p = absl::AsciiStrToLower(cols[3]);
      if (p == "0" || p == "cw") {
        t->set_parity(v1::PARITY_CLOCKWISE);
      } else if (p == "1" || p == "ccw") {
        t->set_parity(v1::PARITY_COUNTER_CLOCKWISE);
      } else if (!p.empty()) {
        return absl::InvalidArgumentError(absl::StrFormat("%s:%d: parity '%s' (expected 0, 1, cw or ccw)", path, line_no, cols[3]));
      }
    }
  }
  if (!header) return absl::InvalidArgumentError(absl::StrFormat("%s: empty", path));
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
    if (o.tls_cert.empty() != o.tls_key.empty()) return absl::InvalidArgumentError("--tls-cert and --tls-key go together");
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
  return ParseCsv(*text, path);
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
  so.constrained_parity = info.constrained_parity() == v1::PARITY_COUNTER_CLOCKWISE ? Parity::kCounterClockwise : Parity::kClockwise;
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
      t->set_parity(drawn->parity[i] == Parity::kClockwise ? v1::PARITY_CLOCKWISE : v1::PARITY_COUNTER_CLOCKWISE);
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

}  // namespace astroconv::client
