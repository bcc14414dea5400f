#include "core/data/dataset.h"

#include <hdf5.h>

#include <filesystem>
#include <fstream>

#include "gtest/gtest.h"
#include "tests/test_paths.h"

namespace astroconv {
namespace {

class DatasetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("dataset");
    plane_ = *FocalPlane::Hexagonal(19);
    sim_ = std::make_unique<Simulator>(*Simulator::Create(plane_, SimulatorParams{}));
    header_.layout = plane_.name();
    header_.seed = 4;
    header_.runs = 3;
    for (const auto& r : plane_.robots()) header_.bases.push_back(r.base);
    header_.fiducials = {{100.0, 0.0}};
    header_.simulator_params = sim_->ParamsJson();
    header_.created_by = "dataset_test";
    const TargetSampler sampler(plane_, ArmLengths{}, CollisionModel{}, sim_->grid(),
                                SamplerOptions{});
    for (int i = 0; i < 3; ++i) {
      Rng rng(RunSeed(4, static_cast<std::uint64_t>(i)));
      const Assignment a = *sampler.Sample(rng);
      runs_.push_back(MakeRunRecord(a, *sim_->Run(a)));
    }
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string WriteRuns(const std::string& name, std::vector<int> which) {
    const std::string path = dir_ + "/" + name;
    auto w = DatasetWriter::Create(path, header_, false);
    EXPECT_TRUE(w.ok()) << w.status();
    for (int i : which) EXPECT_TRUE((*w)->Write(i, runs_[static_cast<size_t>(i)]).ok());
    EXPECT_TRUE((*w)->Close().ok());
    return path;
  }

  std::string dir_;
  FocalPlane plane_ = FocalPlane::SdssV487();
  std::unique_ptr<Simulator> sim_;
  DatasetHeader header_;
  std::vector<RunRecord> runs_;
};

TEST_F(DatasetTest, RoundTrip) {
  const std::string path = WriteRuns("a.h5", {0, 1, 2});
  auto d = Dataset::Load(path);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->runs(), 3);
  EXPECT_EQ(d->robots(), 19);
  EXPECT_EQ(d->header().layout, "hex-19");
  EXPECT_EQ(d->header().seed, 4u);
  EXPECT_EQ(d->header().simulator_params, header_.simulator_params);
  EXPECT_EQ(d->header().created_by, "dataset_test");
  ASSERT_EQ(d->header().fiducials.size(), 1u);
  std::vector<std::uint64_t> hashes;
  for (int i = 0; i < 3; ++i) {
    const RunRecord r = d->Run(i);
    const RunRecord& w = runs_[static_cast<size_t>(i)];
    for (int k = 0; k < 19; ++k) {
      const size_t kk = static_cast<size_t>(k);
      EXPECT_EQ(r.targets[kk].x, w.targets[kk].x);
      EXPECT_EQ(r.targets[kk].y, w.targets[kk].y);
      EXPECT_EQ(r.parity[kk], w.parity[kk]);
      EXPECT_EQ(r.converged[kk], w.converged[kk]);
      EXPECT_EQ(r.arrival_step[kk], w.arrival_step[kk]);
      EXPECT_EQ(r.final_alpha_deg[kk], w.final_alpha_deg[kk]);
    }
    EXPECT_EQ(r.steps, w.steps);
    EXPECT_EQ(r.stop_reason, w.stop_reason);
    hashes.push_back(RunOutcomeHash(w.targets, w.parity, w.converged));
  }
  EXPECT_EQ(d->OutcomeChecksum(), OutcomeChecksum(hashes));
  EXPECT_EQ(d->OutcomeChecksum().size(), 16u);
}

TEST_F(DatasetTest, OutcomeChecksumDependsOnOutcomes) {
  std::vector<std::uint64_t> h1, h2;
  for (const auto& r : runs_) h1.push_back(RunOutcomeHash(r.targets, r.parity, r.converged));
  RunRecord changed = runs_[1];
  changed.converged[3] ^= 1;
  h2 = h1;
  h2[1] = RunOutcomeHash(changed.targets, changed.parity, changed.converged);
  EXPECT_NE(OutcomeChecksum(h1), OutcomeChecksum(h2));
}

TEST_F(DatasetTest, IncompleteFileIsRefusedUnlessAsked) {
  const std::string path = WriteRuns("b.h5", {0, 2});
  auto d = Dataset::Load(path);
  EXPECT_EQ(d.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(d.status().message().find("2 of 3"), std::string::npos) << d.status();
  auto partial = Dataset::Load(path, true);
  ASSERT_TRUE(partial.ok());
  EXPECT_TRUE(partial->done(0));
  EXPECT_FALSE(partial->done(1));
  EXPECT_EQ(partial->completed_runs(), 2);
  EXPECT_EQ(partial->CompleteRuns(), (std::vector<int>{0, 2}));
  EXPECT_EQ(partial->CompleteRuns(2), (std::vector<int>{0}));
  EXPECT_EQ(partial->CompleteRuns(0), (std::vector<int>{}));
  EXPECT_EQ(partial->CompleteRuns(10), (std::vector<int>{0, 2}));
}

TEST_F(DatasetTest, ResumeKeepsDoneRunsAndFinishes) {
  const std::string path = WriteRuns("c.h5", {1});
  auto w = DatasetWriter::OpenForResume(path, header_);
  ASSERT_TRUE(w.ok()) << w.status();
  EXPECT_EQ((*w)->done(), (std::vector<bool>{false, true, false}));
  ASSERT_TRUE((*w)->Write(0, runs_[0]).ok());
  ASSERT_TRUE((*w)->Write(2, runs_[2]).ok());
  ASSERT_TRUE((*w)->Close().ok());
  auto d = Dataset::Load(path);
  ASSERT_TRUE(d.ok()) << d.status();
  const std::string full = WriteRuns("full.h5", {0, 1, 2});
  EXPECT_EQ(d->OutcomeChecksum(), Dataset::Load(full)->OutcomeChecksum());
}

TEST_F(DatasetTest, ResumeRefusesAnotherJob) {
  const std::string path = WriteRuns("d.h5", {0});
  DatasetHeader other = header_;
  other.seed = 5;
  auto w = DatasetWriter::OpenForResume(path, other);
  EXPECT_EQ(w.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(w.status().message().find("seed"), std::string::npos) << w.status();
}

TEST_F(DatasetTest, ExistingFileIsNotOverwrittenByDefault) {
  const std::string path = WriteRuns("e.h5", {0});
  EXPECT_EQ(DatasetWriter::Create(path, header_, false).status().code(),
            absl::StatusCode::kAlreadyExists);
  EXPECT_TRUE(DatasetWriter::Create(path, header_, true).ok());
}

// Flips one byte of run 1's targets in the file, below HDF5: silent corruption on disk.
TEST_F(DatasetTest, CorruptRunIsDetected) {
  const std::string path = WriteRuns("f.h5", {0, 1, 2});
  haddr_t offset = HADDR_UNDEF;
  {
    hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    hid_t ds = H5Dopen2(file, "/runs/targets_mm", H5P_DEFAULT);
    offset = H5Dget_offset(ds);
    H5Dclose(ds);
    H5Fclose(file);
  }
  ASSERT_NE(offset, HADDR_UNDEF);
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    const std::streamoff pos = static_cast<std::streamoff>(offset + 19 * 16 + 5 * 16 + 3);
    f.seekg(pos);
    char c = 0;
    f.read(&c, 1);
    c = static_cast<char>(c ^ 0x40);
    f.seekp(pos);
    f.write(&c, 1);
  }
  auto d = Dataset::Load(path);
  EXPECT_EQ(d.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(d.status().message().find("run 1"), std::string::npos) << d.status();
  // When resuming, a torn run is simply done again.
  auto partial = Dataset::Load(path, true);
  ASSERT_TRUE(partial.ok());
  EXPECT_FALSE(partial->done(1));
  EXPECT_TRUE(partial->done(2));
}

TEST_F(DatasetTest, TruncatedFileIsRefused) {
  const std::string path = WriteRuns("g.h5", {0, 1, 2});
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size / 2);
  auto d = Dataset::Load(path);
  EXPECT_EQ(d.status().code(), absl::StatusCode::kDataLoss) << d.status();
  EXPECT_NE(d.status().message().find("truncated or corrupt"), std::string::npos);
}

TEST_F(DatasetTest, OtherFilesAreRefused) {
  const std::string text = dir_ + "/x.h5";
  std::ofstream(text) << "run_id,robot_id\n";
  EXPECT_EQ(Dataset::Load(text).status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(Dataset::Load(dir_ + "/missing.h5").status().code(), absl::StatusCode::kNotFound);
  // An HDF5 file that is not an astroconv dataset.
  const std::string other = dir_ + "/other.h5";
  H5Fclose(H5Fcreate(other.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
  auto d = Dataset::Load(other);
  EXPECT_EQ(d.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(d.status().message().find("format"), std::string::npos) << d.status();
}

TEST_F(DatasetTest, NewerFormatVersionIsRefused) {
  const std::string path = WriteRuns("h.h5", {0, 1, 2});
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  hid_t attr = H5Aopen(file, "format_version", H5P_DEFAULT);
  const int v = 99;
  H5Awrite(attr, H5T_NATIVE_INT, &v);
  H5Aclose(attr);
  H5Fclose(file);
  auto d = Dataset::Load(path);
  EXPECT_EQ(d.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(d.status().message().find("version 99"), std::string::npos) << d.status();
}

TEST_F(DatasetTest, ChangedHeaderIsDetected) {
  const std::string path = WriteRuns("i.h5", {0, 1, 2});
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  hid_t attr = H5Aopen(file, "seed", H5P_DEFAULT);
  const unsigned long long seed = 5;
  H5Awrite(attr, H5T_NATIVE_ULLONG, &seed);
  H5Aclose(attr);
  H5Fclose(file);
  auto d = Dataset::Load(path);
  EXPECT_EQ(d.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(d.status().message().find("header checksum"), std::string::npos) << d.status();
}

}  // namespace
}  // namespace astroconv
