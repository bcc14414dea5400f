#include "core/plane/focal_plane.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "gtest/gtest.h"
#include "tests/test_paths.h"

namespace astroconv {
namespace {

TEST(FocalPlane, DefaultLayoutCounts) {
  const FocalPlane plane = FocalPlane::SdssV487();
  EXPECT_EQ(plane.name(), "sdss-v-487");
  EXPECT_EQ(plane.robot_count(), 487);
  EXPECT_TRUE(plane.fiducials().empty());
  const std::map<int, int> want{{3, 26}, {4, 32}, {5, 20}, {6, 409}};
  EXPECT_EQ(plane.NeighbourhoodTypeCounts(), want);
}

TEST(FocalPlane, NeighboursAreOnePitchApartAndSymmetric) {
  const FocalPlane plane = FocalPlane::SdssV487();
  for (const RobotSite& r : plane.robots()) {
    ASSERT_LE(r.neighbours.size(), 6u);
    for (int j : r.neighbours) {
      EXPECT_NEAR(Norm(plane.robot(j).base - r.base), 22.4, 1e-9);
      const auto& back = plane.robot(j).neighbours;
      EXPECT_NE(std::find(back.begin(), back.end(), r.id), back.end());
    }
  }
}

TEST(FocalPlane, HexagonalOrderAndTieBreak) {
  auto plane = FocalPlane::Hexagonal(19);
  ASSERT_TRUE(plane.ok());
  // The centre, then the first ring by angle from +x, counter-clockwise.
  EXPECT_NEAR(plane->robot(0).base.x, 0.0, 1e-12);
  EXPECT_NEAR(plane->robot(1).base.x, 22.4, 1e-9);
  EXPECT_NEAR(plane->robot(1).base.y, 0.0, 1e-9);
  EXPECT_GT(plane->robot(2).base.y, 0.0);  // 60 deg
  for (int i = 1; i < plane->robot_count(); ++i) {
    EXPECT_LE(Norm(plane->robot(i - 1).base), Norm(plane->robot(i).base) + 1e-9);
  }
  // Smaller layouts are prefixes of larger ones.
  const FocalPlane big = FocalPlane::SdssV487();
  for (int i = 0; i < 19; ++i) {
    EXPECT_EQ(plane->robot(i).base.x, big.robot(i).base.x);
    EXPECT_EQ(plane->robot(i).base.y, big.robot(i).base.y);
  }
  // The 487th site is cut inside a shell of 24 sites at the same distance: the angle decides.
  EXPECT_NEAR(Norm(big.robot(486).base), Norm(big.robot(475).base), 1e-9);
}

TEST(FocalPlane, LargeLayoutsAreFast) {
  auto plane = FocalPlane::Hexagonal(20000);
  ASSERT_TRUE(plane.ok());
  EXPECT_EQ(plane->robot_count(), 20000);
  EXPECT_EQ(plane->NeighbourhoodTypeCounts().at(6), 19496);
}

TEST(FocalPlane, RejectsBadCounts) {
  EXPECT_EQ(FocalPlane::Hexagonal(0).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(MakeLayout("nope", "").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(MakeLayout("sdss-v-apo", "").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(MakeLayout("hex-12x", "").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(MakeLayout("hex-37", "")->robot_count(), 37);
}

TEST(FocalPlane, RejectsCoincidentBases) {
  std::vector<RobotSite> sites(2);
  sites[0].base = {0, 0};
  sites[1].base = {0.5, 0};
  EXPECT_EQ(FocalPlane::FromSites("x", 22.4, sites, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(FocalPlane, ReadsTheSdssVWokTables) {
  const std::string dir = testing::WokDir();
  if (dir.empty()) GTEST_SKIP() << "../shared/data/sdss-v-wok not present";
  auto plane = FocalPlane::LoadSdssWok(dir);
  ASSERT_TRUE(plane.ok()) << plane.status();
  EXPECT_EQ(plane->robot_count(), 500);
  EXPECT_EQ(plane->fiducials().size(), 60u);
  // Neighbour counts as the table's README gives them.
  const std::map<int, int> want{{3, 18}, {4, 80}, {5, 230}, {6, 172}};
  EXPECT_EQ(plane->NeighbourhoodTypeCounts(), want);
  EXPECT_EQ(plane->robot(0).hole_id, "R-13C1");
  EXPECT_EQ(plane->robot(0).positioner_id, 1004);  // positionerTable.csv's first row
  EXPECT_EQ(plane->robot(3).positioner_id, 1118);
  std::set<int> ids;
  for (const RobotSite& r : plane->robots()) ids.insert(r.positioner_id);
  EXPECT_EQ(ids.size(), 500u);
  EXPECT_EQ(ids.count(0), 0u);
  EXPECT_NEAR(plane->robot(0).base.x, -145.6, 1e-9);
  EXPECT_NEAR(plane->robot(0).base.y, -252.1866, 1e-9);
  EXPECT_EQ(plane->fiducials()[0].name, "F0");
  // Fiducials take lattice places of their own: none is closer than a pitch to a robot, and
  // the inner ones are exactly one pitch from their nearest robot.
  int one_pitch = 0;
  for (const Fiducial& f : plane->fiducials()) {
    double nearest = 1e9;
    for (const RobotSite& r : plane->robots())
      nearest = std::min(nearest, Norm(r.base - f.position));
    EXPECT_GT(nearest, 22.3) << f.name;
    one_pitch += std::abs(nearest - 22.4) < 0.1 ? 1 : 0;
  }
  EXPECT_GT(one_pitch, 30);
}

class WokFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("wok");
    Write("wokCoords.csv",
          ",wokID,holeID,holeType,xWok,yWok\n0,w,R0C0,Boss,0,0\n1,w,R0C1,Boss,22.4,0\n2,w,R0C2,"
          "Fiducial,44.8,0\n");
    Write("positionerTable.csv", ",positionerID,holeID\n0,10,R0C0\n1,11,R0C1\n");
    Write("fiducialCoords.csv", ",id,xWok,yWok,holeID\n0,F0,44.8,0,R0C2\n");
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  void Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ + "/" + name) << text;
  }
  std::string dir_;
};

TEST_F(WokFiles, SmallTablesLoad) {
  auto plane = FocalPlane::LoadSdssWok(dir_);
  ASSERT_TRUE(plane.ok()) << plane.status();
  EXPECT_EQ(plane->robot_count(), 2);
  EXPECT_EQ(plane->NeighbourhoodType(0), 1);
  EXPECT_EQ(plane->fiducials().size(), 1u);
}

TEST_F(WokFiles, MissingFileIsNamed) {
  std::filesystem::remove(dir_ + "/fiducialCoords.csv");
  auto plane = FocalPlane::LoadSdssWok(dir_);
  EXPECT_EQ(plane.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(plane.status().message().find("fiducialCoords.csv"), std::string::npos);
}

TEST_F(WokFiles, UnknownHoleIsReportedWithItsLine) {
  Write("positionerTable.csv", ",positionerID,holeID\n0,10,R0C0\n1,11,R9C9\n");
  auto plane = FocalPlane::LoadSdssWok(dir_);
  EXPECT_EQ(plane.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(plane.status().message().find("positionerTable.csv:3"), std::string::npos)
      << plane.status();
  EXPECT_NE(plane.status().message().find("R9C9"), std::string::npos);
}

TEST_F(WokFiles, BadNumberIsReportedWithLineAndColumn) {
  Write("wokCoords.csv", ",wokID,holeID,holeType,xWok,yWok\n0,w,R0C0,Boss,zero,0\n");
  auto plane = FocalPlane::LoadSdssWok(dir_);
  EXPECT_EQ(plane.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(plane.status().message().find("wokCoords.csv:2"), std::string::npos) << plane.status();
  EXPECT_NE(plane.status().message().find("xWok"), std::string::npos);
}

TEST_F(WokFiles, MissingColumnIsNamed) {
  Write("fiducialCoords.csv", ",id,xWok,holeID\n0,F0,44.8,R0C2\n");
  auto plane = FocalPlane::LoadSdssWok(dir_);
  EXPECT_NE(plane.status().message().find("yWok"), std::string::npos) << plane.status();
}

TEST_F(WokFiles, RaggedRowIsRejected) {
  Write("positionerTable.csv", ",positionerID,holeID\n0,10\n");
  auto plane = FocalPlane::LoadSdssWok(dir_);
  EXPECT_EQ(plane.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(plane.status().message().find(":2"), std::string::npos) << plane.status();
}

TEST(FocalPlane, PairsWithinRange) {
  const FocalPlane plane = FocalPlane::SdssV487();
  const auto pairs = plane.RobotPairsWithin(48.8);
  // Brute force over all pairs.
  size_t brute = 0;
  for (int i = 0; i < plane.robot_count(); ++i)
    for (int j = i + 1; j < plane.robot_count(); ++j)
      brute += Norm(plane.robot(i).base - plane.robot(j).base) < 48.8 ? 1 : 0;
  EXPECT_EQ(pairs.size(), brute);
}

}  // namespace
}  // namespace astroconv

namespace astroconv {
namespace {

// Found by the bundle fuzzer: a base far beyond any focal plane overflowed the neighbour grid.
TEST(FocalPlane, BasesMustBeFiniteAndWithinAKilometre) {
  EXPECT_EQ(FocalPlane::FromBases("x", {{0, 0}, {9e182, 0}}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FocalPlane::FromBases("x", {{0, 0}, {0, std::nan("")}}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FocalPlane::FromBases("x", {{0, 0}}, {{-2e6, 0}}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(FocalPlane::FromBases("x", {{0, 0}, {22.4, 0}}).ok());
}

}  // namespace
}  // namespace astroconv
