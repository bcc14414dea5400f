// Given assignments (core/plan/assignment_file.h, CheckAssignment in core/sim/target_sampler.h):
// the CSV reader's columns and errors, and the checks made before such an assignment is simulated.
#include "core/plan/assignment_file.h"

#include <fstream>
#include <string>

#include "gtest/gtest.h"
#include "tests/test_paths.h"

namespace astroconv {
namespace {

using testing::WriteTempFile;

TEST(AssignmentFile, CandidatesParitiesAndErrors) {
  const FocalPlane plane = *FocalPlane::Hexagonal(2);  // bases (0, 0) and (22.4, 0)
  // Two candidates (given out of order), parity by name and number, an extra column.
  auto file = ReadAssignmentCsv(WriteTempFile("assign-ok.csv",
                                              "candidate,robot_id,x_mm,y_mm,parity,target_id\n"
                                              "7,1,30,0,ccw,\n"
                                              "7,0,10,0,1,4\n"
                                              "2,0,-10,0,0,\n"
                                              "2,1,20,10,cw,5\n"),
                                plane, Parity::kClockwise);
  ASSERT_TRUE(file.ok()) << file.status();
  ASSERT_EQ(file->candidates, (std::vector<long long>{2, 7}));
  EXPECT_TRUE(file->has_parity);
  EXPECT_EQ(file->assignments[0].targets[1].x, 20.0);
  EXPECT_EQ(file->assignments[1].targets[0].x, 10.0);
  EXPECT_EQ(file->assignments[1].parity[0], Parity::kCounterClockwise);
  EXPECT_EQ(file->assignments[1].parity[1], Parity::kCounterClockwise);
  EXPECT_EQ(file->assignments[0].parity[1], Parity::kClockwise);
  // No candidate column: one assignment; no parity column: the default.
  auto one =
      ReadAssignmentCsv(WriteTempFile("assign-one.csv", "robot_id,x_mm,y_mm\n0,10,0\n1,30,0\n"),
                        plane, Parity::kCounterClockwise);
  ASSERT_TRUE(one.ok()) << one.status();
  EXPECT_EQ(one->assignments.size(), 1u);
  EXPECT_EQ(one->assignments[0].parity[1], Parity::kCounterClockwise);

  struct Bad {
    const char* text;
    const char* message;
  };
  for (const Bad& b : {
           Bad{"robot_id,x_mm,y_mm\n0,10,0\n", "assignment 0 has no row for robot 1"},
           Bad{"robot_id,x_mm,y_mm\n0,10,0\n1,30,0\n0,11,0\n",
               ":4: robot 0 is given twice in assignment 0 (also line 2)"},
           Bad{"robot_id,x_mm,y_mm\n0,10,0\n2,30,0\n", ":3: robot_id 2 is not in layout"},
           Bad{"robot_id,x_mm,y_mm\n0,ten,0\n1,30,0\n",
               ":2: column 'x_mm': 'ten' is not a finite number"},
           Bad{"robot_id,x_mm,y_mm,parity\n0,10,0,up\n1,30,0,0\n", ":2: column 'parity'"},
           Bad{"robot_id,x_mm\n0,10\n", "no column 'y_mm'"},
       }) {
    auto bad =
        ReadAssignmentCsv(WriteTempFile("assign-bad.csv", b.text), plane, Parity::kClockwise);
    EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument) << b.text;
    EXPECT_NE(bad.status().message().find(b.message), std::string::npos) << bad.status();
  }
}

// Robot 0 at alpha 0, beta 90 has its beta arm on (7.4, 0)-(7.4, 15); robot 1 (base 22.4, 0)
// at alpha 180, beta 20 crosses x = 7.4 within 2.8 mm of it: a collision at the targets.
TEST(CheckAssignment, ReachAndStaticCollisions) {
  const FocalPlane plane = *FocalPlane::Hexagonal(2);
  const ArmLengths arms;
  const CollisionModel collision;
  const PoseGrid grid;
  Assignment a;
  a.parity.assign(2, Parity::kClockwise);
  a.targets = {ForwardKinematics(arms, {0, 0}, {0, 90}),
               ForwardKinematics(arms, {22.4, 0}, {180, 90})};
  EXPECT_TRUE(CheckAssignment(a, plane, arms, collision, grid).ok());
  a.targets[1] = ForwardKinematics(arms, {22.4, 0}, {180, 20});
  const absl::Status crossing = CheckAssignment(a, plane, arms, collision, grid);
  EXPECT_EQ(crossing.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(crossing.message().find("robots 0 and 1 collide at their targets"), std::string::npos)
      << crossing;
  a.targets[1] = {90.0, 0.0};
  const absl::Status far = CheckAssignment(a, plane, arms, collision, grid);
  EXPECT_NE(far.message().find("robot 1: target (90, 0) is 67.6 mm from its base"),
            std::string::npos)
      << far;
  a.targets.pop_back();
  EXPECT_EQ(CheckAssignment(a, plane, arms, collision, grid).code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace astroconv
