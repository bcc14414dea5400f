// Fields of targets (core/plan/field.h): generation, reachability, priorities, the CSV round trip
// and its errors.
#include "core/plan/field.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "gtest/gtest.h"
#include "tests/test_paths.h"

namespace astroconv {
namespace {

using testing::WriteTempFile;

TEST(Field, GeneratedTargetsAreReachableAndCounted) {
  const FocalPlane plane = FocalPlane::SdssV487();
  const ArmLengths arms;
  auto field = Field::Generate(plane, arms, FieldOptions{}, 7);
  ASSERT_TRUE(field.ok()) << field.status();
  ASSERT_EQ(field->targets().size(), 974u);  // 2 a robot
  EXPECT_EQ(field->robots(), 487);
  long long pairs = 0;
  for (size_t k = 0; k < field->targets().size(); ++k) {
    const FieldTarget& t = field->targets()[k];
    EXPECT_EQ(t.id, static_cast<long long>(k));
    // Exactly the robots that reach it, by brute force.
    std::vector<int> reach;
    for (const RobotSite& r : plane.robots()) {
      if (IsReachable(arms, r.base, t.position)) reach.push_back(r.id);
    }
    EXPECT_EQ(field->RobotsReaching(static_cast<int>(k)), reach) << "target " << k;
    pairs += static_cast<long long>(reach.size());
  }
  EXPECT_EQ(field->reachable_pairs(), pairs);
  long long from_robots = 0;
  for (int r = 0; r < 487; ++r) from_robots += static_cast<long long>(field->TargetsOf(r).size());
  EXPECT_EQ(from_robots, pairs);
  // About 3 robots reach a point (3.2 in the interior, fewer at the edge).
  const double mean = static_cast<double>(pairs) / 974.0;
  EXPECT_GT(mean, 2.6);
  EXPECT_LT(mean, 3.3);
  EXPECT_EQ(field->skipped(), 0);
}

TEST(Field, PrioritiesFollowTheirSharesAndSeedsRepeat) {
  const FocalPlane plane = FocalPlane::SdssV487();
  FieldOptions options;
  options.targets_per_robot = 20;  // 9,740 targets: shares within a few percent
  options.priorities = 3;
  auto a = Field::Generate(plane, ArmLengths{}, options, 1);
  auto b = Field::Generate(plane, ArmLengths{}, options, 1);
  auto c = Field::Generate(plane, ArmLengths{}, options, 2);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  double count[3] = {0, 0, 0};
  for (const FieldTarget& t : a->targets()) {
    ASSERT_GE(t.priority, 1);
    ASSERT_LE(t.priority, 3);
    ++count[t.priority - 1];
  }
  const double n = static_cast<double>(a->targets().size());
  EXPECT_NEAR(count[0] / n, 1.0 / 6.0, 0.02);
  EXPECT_NEAR(count[1] / n, 2.0 / 6.0, 0.02);
  EXPECT_NEAR(count[2] / n, 3.0 / 6.0, 0.02);
  ASSERT_EQ(a->targets().size(), b->targets().size());
  for (size_t k = 0; k < a->targets().size(); ++k) {
    EXPECT_EQ(a->targets()[k].position.x, b->targets()[k].position.x);
    EXPECT_EQ(a->targets()[k].priority, b->targets()[k].priority);
  }
  EXPECT_NE(a->targets()[0].position.x, c->targets()[0].position.x);
  options.priorities = 0;
  EXPECT_EQ(Field::Generate(plane, ArmLengths{}, options, 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  options.priorities = 3;
  options.targets_per_robot = -1;
  EXPECT_EQ(Field::Generate(plane, ArmLengths{}, options, 1).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(Field, CsvRoundTripIsExact) {
  const FocalPlane plane = FocalPlane::SdssV487();
  auto field = Field::Generate(plane, ArmLengths{}, FieldOptions{}, 3);
  ASSERT_TRUE(field.ok());
  const std::string path = ::testing::TempDir() + "/field-roundtrip.csv";
  ASSERT_TRUE(field->WriteCsv(path).ok());
  auto back = Field::ReadCsv(path, plane, ArmLengths{});
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->targets().size(), field->targets().size());
  EXPECT_EQ(back->skipped(), 0);
  for (size_t k = 0; k < field->targets().size(); ++k) {
    EXPECT_EQ(back->targets()[k].id, field->targets()[k].id);
    EXPECT_EQ(back->targets()[k].position.x, field->targets()[k].position.x);
    EXPECT_EQ(back->targets()[k].position.y, field->targets()[k].position.y);
    EXPECT_EQ(back->targets()[k].priority, field->targets()[k].priority);
  }
  EXPECT_EQ(back->reachable_pairs(), field->reachable_pairs());
  std::filesystem::remove(path);
}

TEST(Field, ImportSkipsUnreachableTargetsAndNamesBadLines) {
  const FocalPlane plane = *FocalPlane::Hexagonal(1);  // one robot, at the origin
  const ArmLengths arms;
  // Target 5 lies at the base (in the annulus' hole), 6 and 7 far off the plane; columns in another
  // order, and an extra column, are fine.
  auto field = Field::ReadCsv(WriteTempFile("field-ok.csv",
                                            "priority,note,target_id,x_mm,y_mm\n"
                                            "1,a,10,15.0,0.0\n"
                                            "2,b,11,-10.0,12.0\n"
                                            "# a comment\n"
                                            "3,c,5,0.0,0.0\n"
                                            "1,d,6,900.0,0.0\n"
                                            "1,e,7,2.5e154,-1e300\n"),
                              plane, arms);
  ASSERT_TRUE(field.ok()) << field.status();
  EXPECT_EQ(field->targets().size(), 2u);
  // Target 7, far beyond any plane (the validation fuzzer's find: its cell index overflowed a
  // long long), is skipped like any other target out of reach.
  EXPECT_EQ(field->skipped(), 3);
  EXPECT_EQ(field->targets()[1].id, 11);
  EXPECT_EQ(field->priorities(), 2);

  struct Bad {
    const char* text;
    absl::StatusCode code;
    const char* message;
  };
  for (const Bad& b : {
           Bad{"target_id,x_mm,y_mm,priority\n1,15,0,1\n2,abc,0,1\n",
               absl::StatusCode::kInvalidArgument,
               ":3: column 'x_mm': 'abc' is not a finite number"},
           Bad{"target_id,x_mm,y_mm,priority\n1,15,0,1\n1,16,0,2\n",
               absl::StatusCode::kInvalidArgument, ":3: target_id 1 is given twice (also line 2)"},
           Bad{"target_id,x_mm,y_mm,priority\n1,15,0,0\n", absl::StatusCode::kInvalidArgument,
               ":2: column 'priority': 0 is not in 1..1000000"},
           Bad{"target_id,x_mm,y_mm,priority\n1.5,15,0,1\n", absl::StatusCode::kInvalidArgument,
               ":2: column 'target_id': '1.5' is not an integer"},
           Bad{"target_id,x_mm,priority\n1,15,1\n", absl::StatusCode::kInvalidArgument,
               "no column 'y_mm'"},
           Bad{"target_id,x_mm,y_mm,priority\n1,15,0\n", absl::StatusCode::kInvalidArgument, ":2:"},
       }) {
    auto bad = Field::ReadCsv(WriteTempFile("field-bad.csv", b.text), plane, arms);
    EXPECT_EQ(bad.status().code(), b.code) << b.text << bad.status();
    EXPECT_NE(bad.status().message().find(b.message), std::string::npos) << bad.status();
  }
  EXPECT_EQ(
      Field::ReadCsv(::testing::TempDir() + "/no-such-field.csv", plane, arms).status().code(),
      absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace astroconv
