// What astroconv-client is made of, reusable by tests: channels (plain, TLS, mTLS), assignment
// files (JSON or CSV) and random assignments drawn like the simulator's.
#ifndef ASTROCONV_CLIENT_CLIENT_LIB_H_
#define ASTROCONV_CLIENT_CLIENT_LIB_H_

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "astroconv/v1/convergence.pb.h"
#include "grpcpp/channel.h"

namespace astroconv::client {

struct ChannelOptions {
  std::string target = "localhost:50051";
  std::string tls_ca;             // PEM roots: use TLS, verify the server against them
  std::string tls_cert, tls_key;  // PEM: present a client certificate (mTLS)
  std::string tls_server_name;    // override the name checked in the server's certificate
  int max_message_bytes = 32 << 20;
  // Channels with different indexes open their own connections (bench's parallel clients).
  int connection_index = 0;
};

// Error: INVALID_ARGUMENT for unreadable PEM files or a cert without key.
absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(const ChannelOptions& options);

// An assignment file: JSON (the Assignment message in proto JSON: {"targets": [{"robot_id": 0,
// "x_mm": 1.5, "y_mm": -3.0, "parity": "PARITY_CLOCKWISE"}, ...], "label": "..."}) or CSV
// (header robot_id,x_mm,y_mm[,parity] with parity 0/1/cw/ccw), chosen by content.
// Errors: NOT_FOUND; INVALID_ARGUMENT naming the line or the JSON error.
absl::StatusOr<v1::Assignment> ReadAssignmentFile(const std::string& path);
// A RankRequest's candidates file: JSON {"candidates": [Assignment, ...]}.
absl::StatusOr<v1::RankRequest> ReadCandidatesFile(const std::string& path);

// A random complete assignment for the served layout: every target drawn uniformly in its
// robot's reach annulus, collision-free at the targets, like `astroconv simulate` does.
absl::StatusOr<v1::Assignment> RandomAssignment(const v1::ModelInfo& info, std::uint64_t seed);

// The planner loop's files (docs/PLANNER.md), read as the server takes them (it validates):
// a field, target_id,x_mm,y_mm,priority -> OptimizeRequest.field;
absl::Status ReadFieldCsv(const std::string& path, v1::OptimizeRequest* request);
// an assignment, robot_id,x_mm,y_mm[,parity][,target_id] (target_id empty: sky);
absl::StatusOr<v1::PlannedAssignment> ReadPlannedCsv(const std::string& path);
// the robots that deadlocked, robot_id[,converged] (rows with converged = 1 are skipped).
absl::Status ReadDeadlockedCsv(const std::string& path, v1::OptimizeRequest* request);
// Writes robot_id,x_mm,y_mm,parity,target_id (parity 0/1), positions to the last bit.
absl::Status WritePlannedCsv(const std::string& path, const v1::PlannedAssignment& assignment);

// The proto as JSON with the .proto field names (predicted_convergence_rate, robots, ...).
std::string ToJson(const google::protobuf::Message& message);

}  // namespace astroconv::client

#endif  // ASTROCONV_CLIENT_CLIENT_LIB_H_
