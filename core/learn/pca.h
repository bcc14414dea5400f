// Principal-component analysis of a feature matrix: the share of the total variance each
// principal component explains. Used for the paper's argument (§4.2) that parity must be scaled
// down (to ±0.5) so that it does not dominate the variance of the generalized features.
#ifndef ASTROCONV_CORE_LEARN_PCA_H_
#define ASTROCONV_CORE_LEARN_PCA_H_

#include <vector>

namespace astroconv {

// Explained-variance ratios, descending, of `rows` (row-major, `dimension` columns), from the
// eigenvalues of the sample covariance. Empty for fewer than two rows.
std::vector<double> ExplainedVarianceRatios(const std::vector<double>& rows, int dimension);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_PCA_H_
