// SVM hyperparameters (omega_1, sigma) per neighbourhood type (NT = neighbour count), with the
// paper's tables as defaults and a small CSV file format that `astroconv tune` writes and
// `astroconv train --hyper` reads:
//   neighbourhood_type,omega1,sigma[,knn_k]
//   6,0.277,0.86,51
// An NT absent from the table takes the nearest NT's values (the smaller NT on a tie).
#ifndef ASTROCONV_CORE_MODEL_HYPERPARAMETERS_H_
#define ASTROCONV_CORE_MODEL_HYPERPARAMETERS_H_

#include <map>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/plane/assignment.h"

namespace astroconv {

struct Hyper {
  double omega1 = 1.0;
  double sigma = 1.0;
  // The k-NN baseline's K tuned beside the SVM (0: not given).
  int knn_k = 0;

  bool operator==(const Hyper&) const = default;
};

class HyperTable {
 public:
  HyperTable() = default;
  explicit HyperTable(std::map<int, Hyper> by_nt) : by_nt_(std::move(by_nt)) {}

  // Paper Table 1 case I (constrained) or Table 2 case I (generalized), omega_1 / sigma per
  // neighbour count: Macktoobian et al., JATIS 7(1) 018003 (2021), e.g. constrained NT6 0.277 /
  // 0.86.
  static HyperTable PaperCaseI(Scenario scenario);
  // Errors: NOT_FOUND, INVALID_ARGUMENT naming the line.
  static absl::StatusOr<HyperTable> ReadCsv(const std::string& path);
  absl::Status WriteCsv(const std::string& path) const;

  // The values for neighbourhood type `nt` (nearest NT in the table). Precondition: !empty().
  Hyper For(int nt) const;
  bool empty() const { return by_nt_.empty(); }
  const std::map<int, Hyper>& entries() const { return by_nt_; }

 private:
  std::map<int, Hyper> by_nt_;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_MODEL_HYPERPARAMETERS_H_
