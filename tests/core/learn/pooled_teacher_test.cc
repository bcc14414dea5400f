// core/learn/pooled_teacher: the SVM's and the MLP's decisions against the reference sums, what
// cannot be pooled, and the file (the rows: tests/core/model/pooled_rows_test.cc).
#include "core/learn/pooled_teacher.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/model/svm.h"
#include "gtest/gtest.h"
#include "tests/synthetic_dataset.h"
#include "tests/test_paths.h"

namespace astroconv {
namespace {

FeatureOptions Approach(double clip) {
  FeatureOptions o;
  o.set = FeatureSet::kApproach;
  o.clearance_clip_mm = clip;
  return o;
}

// A rule every interior robot shares (translation invariant): converged when its target lies to
// the right of its base. One pooled SVM learns it from the rows of all of them.
Dataset SharedRuleDataset(const FocalPlane& plane, int runs, std::uint64_t seed) {
  return SyntheticDataset(
      plane, runs, Scenario::kConstrained,
      [&](const Assignment& a, int i) {
        return a.targets[static_cast<size_t>(i)].x > plane.robot(i).base.x + 1.0;
      },
      seed);
}

TEST(PooledTeacher, LearnsASharedRuleAndItsDecisionsAreTheKernelSum) {
  const FocalPlane plane = *FocalPlane::Hexagonal(37);
  const FeatureBuilder features(plane, false, {}, Approach(2.0));
  const Dataset train = SharedRuleDataset(plane, 200, 1);
  const std::vector<int> runs = train.CompleteRuns();
  PooledTrainParams p;
  p.rows = 1000;  // of 1,400 cells
  p.svm.sigma = 1.0;
  p.svm.c = 10.0;
  auto t = TrainPooledTeacher(train, plane, features, runs, p, SequentialRunner);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->rows, 1000);
  EXPECT_EQ(t->robots.size(), 7u);
  EXPECT_GT(t->coef.size(), 0u);
  EXPECT_EQ(t->sv.size(), t->coef.size() * 20);

  const Dataset test = SharedRuleDataset(plane, 40, 2);
  const std::vector<int> test_runs = test.CompleteRuns();
  auto dec = PooledDecisions(*t, plane, features, test, test_runs, SequentialRunner);
  ASSERT_TRUE(dec.ok()) << dec.status();
  const PooledNeighbourhoods pool(plane, features);
  RbfSvm svm;
  svm.dimension = t->dimension;
  svm.gamma = t->gamma;
  svm.rho = t->rho;
  svm.coef = t->coef;
  int right = 0, total = 0;
  const size_t nz = static_cast<size_t>(plane.robot_count());
  for (size_t k = 0; k < test_runs.size(); ++k) {
    std::vector<Vec2> targets;
    std::vector<Parity> parity;
    for (int i = 0; i < plane.robot_count(); ++i) {
      targets.push_back(test.target(test_runs[k], i));
      parity.push_back(test.parity(test_runs[k], i));
    }
    std::vector<bool> pooled(nz, false);
    for (size_t m = 0; m < pool.robots().size(); ++m) {
      const int i = pool.robots()[m];
      pooled[static_cast<size_t>(i)] = true;
      std::vector<double> row(20);
      pool.Row(m, targets.data(), parity.data(), row.data());
      const double want = DecisionValue(svm, t->sv.data(), row.data());
      const double got = (*dec)[k * nz + static_cast<size_t>(i)];
      EXPECT_NEAR(got, want, 1e-9 * (1.0 + std::abs(want)));
      right += (got > 0) == test.converged(test_runs[k], i) ? 1 : 0;
      ++total;
    }
    for (size_t i = 0; i < nz; ++i) {
      if (!pooled[i]) {
        EXPECT_TRUE(std::isnan((*dec)[k * nz + i])) << "robot " << i;
      }
    }
  }
  EXPECT_GE(right, static_cast<int>(0.9 * total)) << right << " of " << total;
}

TEST(PooledTeacher, AnMlpLearnsTheSharedRuleFromEveryRowAndRoundTrips) {
  const FocalPlane plane = *FocalPlane::Hexagonal(37);
  const FeatureBuilder features(plane, false, {}, Approach(2.0));
  const Dataset train = SharedRuleDataset(plane, 300, 1);
  const std::vector<int> runs = train.CompleteRuns();
  PooledTrainParams p;
  p.model = PooledModel::kMlp;
  p.rows = 0;  // every cell of the fitted runs
  p.validation_runs = 30;
  p.mlp.hidden = {32, 16};
  p.mlp.epochs = 30;
  p.mlp.batch = 32;
  p.mlp.learning_rate = 5e-3;
  auto t = TrainPooledTeacher(train, plane, features, runs, p, SequentialRunner);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->model, PooledModel::kMlp);
  EXPECT_EQ(t->rows, 270 * 7);  // the last 30 runs validate
  EXPECT_EQ(t->validation_runs, 30);
  EXPECT_EQ(t->training_runs, 300);
  EXPECT_EQ(t->mlp.sizes, (std::vector<int>{20, 32, 16, 1}));
  EXPECT_TRUE(t->coef.empty());
  EXPECT_GT(t->validation_auc, 0.9);

  const Dataset test = SharedRuleDataset(plane, 40, 2);
  const std::vector<int> test_runs = test.CompleteRuns();
  auto dec = PooledDecisions(*t, plane, features, test, test_runs, SequentialRunner);
  ASSERT_TRUE(dec.ok()) << dec.status();
  const PooledNeighbourhoods pool(plane, features);
  const size_t nz = static_cast<size_t>(plane.robot_count());
  int right = 0, total = 0;
  for (size_t k = 0; k < test_runs.size(); ++k) {
    std::vector<Vec2> targets(nz);
    std::vector<Parity> parity(nz);
    for (size_t u = 0; u < nz; ++u) {
      targets[u] = test.target(test_runs[k], static_cast<int>(u));
      parity[u] = test.parity(test_runs[k], static_cast<int>(u));
    }
    for (size_t m = 0; m < pool.robots().size(); ++m) {
      const int i = pool.robots()[m];
      // The robot's row alone (its own pairs only), then its logit alone: the same bits as the
      // decisions' rows of whole runs through 16 runs' rows at a time (core/model/mlp.h), which
      // a logit served as a feature needs.
      std::vector<double> row(20);
      pool.Row(m, targets.data(), parity.data(), row.data());
      const std::vector<float> rowf(row.begin(), row.end());
      float want = 0.0f;
      t->mlp.Logits(rowf.data(), 1, &want);
      const double got = (*dec)[k * nz + static_cast<size_t>(i)];
      EXPECT_EQ(got, static_cast<double>(want));
      right += (got > 0) == test.converged(test_runs[k], i) ? 1 : 0;
      ++total;
    }
  }
  EXPECT_GE(right, static_cast<int>(0.9 * total)) << right << " of " << total;

  const std::string dir = testing::TempDir("pooled-mlp");
  const std::string path = dir + "/mlp.pool";
  ASSERT_TRUE(SavePooledTeacher(*t, path).ok());
  EXPECT_TRUE(IsPooledTeacherFile(path));
  auto back = LoadPooledTeacher(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->model, PooledModel::kMlp);
  EXPECT_EQ(back->checksum, t->checksum);
  EXPECT_EQ(back->mlp.sizes, t->mlp.sizes);
  EXPECT_EQ(back->mlp.params, t->mlp.params);
  EXPECT_EQ(back->best_epoch, t->best_epoch);
  EXPECT_EQ(back->epochs, 30);
  EXPECT_EQ(back->batch, 32);
  EXPECT_EQ(back->learning_rate, 5e-3);
  EXPECT_EQ(back->validation_logloss, t->validation_logloss);
  EXPECT_EQ(back->ordered, t->ordered);
  auto dec2 = PooledDecisions(*back, plane, features, test, test_runs, SequentialRunner);
  ASSERT_TRUE(dec2.ok()) << dec2.status();
  for (size_t i = 0; i < dec->size(); ++i) {
    if (std::isnan((*dec)[i])) {
      EXPECT_TRUE(std::isnan((*dec2)[i]));
    } else {
      EXPECT_EQ((*dec2)[i], (*dec)[i]);
    }
  }
  std::string bytes;
  {
    std::ifstream f(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(f), {});
  }
  EXPECT_EQ(bytes.rfind("astroconv-pooled-teacher 2\n", 0), 0u);
  std::string flipped = bytes;
  flipped[bytes.size() - 30] ^= 0x01;  // a parameter's byte
  const std::string damaged = dir + "/flipped.pool";
  std::ofstream(damaged, std::ios::binary) << flipped;
  EXPECT_EQ(LoadPooledTeacher(damaged).status().code(), absl::StatusCode::kDataLoss);
  // Fewer than two runs leave none to validate; validation runs that leave none to fit.
  p.validation_runs = 300;
  EXPECT_EQ(TrainPooledTeacher(train, plane, features, runs, p, SequentialRunner).status().code(),
            absl::StatusCode::kInvalidArgument);
  p.validation_runs = 0;
  EXPECT_EQ(TrainPooledTeacher(train, plane, features, {0}, p, SequentialRunner).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(PooledTeacher, RefusesWhatItCannotPool) {
  const FocalPlane plane = *FocalPlane::Hexagonal(37);
  const Dataset d = SharedRuleDataset(plane, 20, 1);
  const std::vector<int> runs = {0, 1, 2, 3};
  PooledTrainParams p;
  p.rows = 10;
  const FeatureBuilder paper(plane, false);
  EXPECT_EQ(TrainPooledTeacher(d, plane, paper, runs, p, SequentialRunner).status().code(),
            absl::StatusCode::kInvalidArgument);
  const FeatureBuilder approach(plane, false, {}, Approach(2.0));
  EXPECT_EQ(TrainPooledTeacher(d, plane, approach, {}, p, SequentialRunner).status().code(),
            absl::StatusCode::kInvalidArgument);
  const FocalPlane seven = *FocalPlane::Hexagonal(7);
  const Dataset d7 = SharedRuleDataset(seven, 20, 1);
  const FeatureBuilder approach7(seven, false, {}, Approach(2.0));
  auto none = TrainPooledTeacher(d7, seven, approach7, runs, p, SequentialRunner);
  EXPECT_EQ(none.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(none.status().message().find("no interior robot"), std::string::npos);
  // A teacher of one layout on runs of another.
  auto t = TrainPooledTeacher(d, plane, approach, runs, p, SequentialRunner);
  ASSERT_TRUE(t.ok()) << t.status();
  auto other = PooledDecisions(*t, seven, approach7, d7, runs, SequentialRunner);
  EXPECT_EQ(other.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(other.status().message().find("robots"), std::string::npos) << other.status();
  // Features other than the teacher's (another clip) would give other rows: refused.
  const FeatureBuilder clip1(plane, false, {}, Approach(1.0));
  auto wrong = PooledDecisions(*t, plane, clip1, d, runs, SequentialRunner);
  EXPECT_EQ(wrong.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(wrong.status().message().find("features differ"), std::string::npos) << wrong.status();
  EXPECT_TRUE(PooledDecisions(*t, plane, approach, d, runs, SequentialRunner).ok());
}

TEST(PooledTeacher, FileRoundTripsAndRefusesDamage) {
  const FocalPlane plane = *FocalPlane::Hexagonal(37);
  const FeatureBuilder features(plane, false, {}, Approach(1.5));
  const Dataset d = SharedRuleDataset(plane, 50, 3);
  const std::vector<int> runs = d.CompleteRuns();
  PooledTrainParams p;
  p.rows = 200;
  p.seed = (std::uint64_t{1} << 63) + 9;  // above long long's range
  auto t = TrainPooledTeacher(d, plane, features, runs, p, SequentialRunner);
  ASSERT_TRUE(t.ok()) << t.status();
  const std::string dir = testing::TempDir("pooled-teacher");
  const std::string path = dir + "/round.pool";
  ASSERT_TRUE(SavePooledTeacher(*t, path).ok());
  EXPECT_TRUE(IsPooledTeacherFile(path));
  auto back = LoadPooledTeacher(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->checksum, t->checksum);
  EXPECT_EQ(back->clip_mm, 1.5);
  EXPECT_EQ(back->seed, (std::uint64_t{1} << 63) + 9);
  EXPECT_EQ(back->ordered, t->ordered);
  EXPECT_EQ(back->ordered.size(), 7 * t->robots.size());
  EXPECT_EQ(back->rows, 200);
  EXPECT_EQ(back->training_checksum, d.OutcomeChecksum());
  EXPECT_EQ(back->robots, t->robots);
  EXPECT_EQ(back->coef, t->coef);
  EXPECT_EQ(back->sv, t->sv);
  EXPECT_EQ(back->rho, t->rho);
  EXPECT_EQ(back->gamma, t->gamma);
  ASSERT_EQ(back->bases.size(), t->bases.size());
  for (size_t i = 0; i < t->bases.size(); ++i) {
    EXPECT_EQ(back->bases[i].x, t->bases[i].x);
    EXPECT_EQ(back->bases[i].y, t->bases[i].y);
  }
  // One byte of the data changed, the file cut short, a file of another kind.
  std::string bytes;
  {
    std::ifstream f(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(f), {});
  }
  auto write = [&](const std::string& name, const std::string& contents) {
    const std::string p2 = dir + "/" + name;
    std::ofstream(p2, std::ios::binary) << contents;
    return p2;
  };
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  auto damaged = LoadPooledTeacher(write("flipped.pool", flipped));
  EXPECT_EQ(damaged.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(damaged.status().message().find("checksum"), std::string::npos);
  EXPECT_EQ(
      LoadPooledTeacher(write("short.pool", bytes.substr(0, bytes.size() - 40))).status().code(),
      absl::StatusCode::kDataLoss);
  std::string v2 = bytes;
  v2[std::string("astroconv-pooled-teacher ").size()] = '3';
  const std::string newer = write("newer.pool", v2);
  EXPECT_TRUE(IsPooledTeacherFile(newer));
  auto refused = LoadPooledTeacher(newer);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("format version"), std::string::npos);
  const std::string other = write("other.pool", "astroconv bundle\n");
  EXPECT_FALSE(IsPooledTeacherFile(other));
  EXPECT_EQ(LoadPooledTeacher(other).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(LoadPooledTeacher(dir + "/nonesuch.pool").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace astroconv
