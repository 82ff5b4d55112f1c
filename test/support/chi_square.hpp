#pragma once
// Chi-square quantiles for test acceptance bands (Wilson-Hilferty approximation, accurate to
// well under 1% for the dof used here).
#include <cmath>

namespace mars::test {
/// Quantile of chi-square with k dof at the standard-normal quantile z (z = +-1.959964 for 95%).
inline double chiSquareQuantile(double k, double z) {
  const double a = 2.0 / (9.0 * k);
  const double c = 1.0 - a + z * std::sqrt(a);
  return k * c * c * c;
}
}  // namespace mars::test
