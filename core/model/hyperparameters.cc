#include "core/model/hyperparameters.h"

#include <cstdlib>
#include <fstream>

#include "absl/strings/str_format.h"
#include "core/base/check.h"
#include "core/base/csv.h"
#include "core/base/status_macros.h"

namespace astroconv {

HyperTable HyperTable::PaperCaseI(Scenario scenario) {
  if (scenario == Scenario::kConstrained) {
    return HyperTable({{2, {0.179, 0.84}},
                       {3, {0.167, 1.47}},
                       {4, {0.167, 0.86}},
                       {5, {0.216, 0.90}},
                       {6, {0.277, 0.86}}});
  }
  return HyperTable({{2, {0.110, 0.99}},
                     {3, {0.140, 0.99}},
                     {4, {0.200, 1.17}},
                     {5, {0.250, 1.55}},
                     {6, {0.290, 1.55}}});
}

absl::StatusOr<HyperTable> HyperTable::ReadCsv(const std::string& path) {
  ASTROCONV_ASSIGN_OR_RETURN(auto table, internal::ReadCsv(path));
  auto nt = table.Column("neighbourhood_type");
  auto w = table.Column("omega1");
  auto s = table.Column("sigma");
  for (const absl::Status& st : {nt.status(), w.status(), s.status()}) {
    if (!st.ok()) return st;
  }
  std::map<int, Hyper> by_nt;
  for (size_t r = 0; r < table.rows.size(); ++r) {
    auto t = table.Integer(r, *nt);
    auto omega = table.Number(r, *w);
    auto sigma = table.Number(r, *s);
    for (const absl::Status& st : {t.status(), omega.status(), sigma.status()}) {
      if (!st.ok()) return st;
    }
    if (*t < 0 || *t > 64 || !(*omega > 0) || !(*sigma > 0)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s:%d: need neighbourhood_type in [0, 64] and positive omega1, sigma",
                          path, table.line_numbers[r]));
    }
    int knn_k = 0;
    if (auto kc = table.Column("knn_k"); kc.ok()) {
      ASTROCONV_ASSIGN_OR_RETURN(auto k, table.Integer(r, *kc));
      if (k < 1 || k > 100000) {
        return absl::InvalidArgumentError(
            absl::StrFormat("%s:%d: knn_k must be in [1, 100000]", path, table.line_numbers[r]));
      }
      knn_k = static_cast<int>(k);
    }
    if (!by_nt.emplace(static_cast<int>(*t), Hyper{*omega, *sigma, knn_k}).second) {
      return absl::InvalidArgumentError(absl::StrFormat("%s:%d: neighbourhood type %d given twice",
                                                        path, table.line_numbers[r], *t));
    }
  }
  if (by_nt.empty()) return absl::InvalidArgumentError(absl::StrFormat("%s: no rows", path));
  return HyperTable(std::move(by_nt));
}

absl::Status HyperTable::WriteCsv(const std::string& path) const {
  std::ofstream out(path);
  if (!out) return absl::PermissionDeniedError(absl::StrFormat("%s: cannot write", path));
  bool with_k = false;
  for (const auto& [nt, h] : by_nt_) with_k = with_k || h.knn_k > 0;
  out << (with_k ? "neighbourhood_type,omega1,sigma,knn_k\n" : "neighbourhood_type,omega1,sigma\n");
  for (const auto& [nt, h] : by_nt_) {
    out << absl::StrFormat("%d,%.6g,%.6g", nt, h.omega1, h.sigma);
    if (with_k) out << absl::StrFormat(",%d", h.knn_k);
    out << "\n";
  }
  return out ? absl::OkStatus() : absl::DataLossError(absl::StrFormat("%s: write failed", path));
}

Hyper HyperTable::For(int nt) const {
  ASTROCONV_CHECK(!by_nt_.empty());
  const Hyper* best = nullptr;
  int best_gap = 1 << 30;
  for (const auto& [t, h] : by_nt_) {
    const int gap = std::abs(t - nt);
    if (gap < best_gap) {  // ascending order: the smaller NT wins a tie
      best_gap = gap;
      best = &h;
    }
  }
  return *best;
}

}  // namespace astroconv
