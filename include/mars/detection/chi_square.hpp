#pragma once
/// @file
/// Chi-square point detector: anomaly when a chi-square statistic exceeds its threshold.
/// Consumes DetectorInput::ChiSquare: inside Mars the IMU residual's r^T S^-1 r with its degrees
/// of freedom (6, or 8 with the tilt channel); alone, any fixed-dof statistic such as an NIS.

#include <cmath>

#include "mars/detection/input.hpp"

namespace mars {

template <typename Scalar> class ChiSquareDetector {
 public:
  static constexpr DetectorInput kInput = DetectorInput::ChiSquare;
  struct Params {
    /// Threshold for `dof` degrees of freedom. The default is for the IMU residual inside Mars
    /// (measured: clean flight in 6 m/s wind with turbulence peaks at 106 for 8 dof; a 3% AR-DoS
    /// sits at a median of 440); a Gaussian chi^2(8) passes 150 with odds far below 1e-15, so
    /// only model error can reach it. For a textbook test use a quantile (chi2(6), 99.9%: 22.46).
    Scalar threshold{Scalar(150)};
    int dof{8};
  };
  ChiSquareDetector() : ChiSquareDetector(Params{}) {}
  explicit ChiSquareDetector(const Params& p) { setParams(p); }

  /// x: a chi-square statistic with params().dof degrees of freedom.
  bool update(Scalar x) { return test(x, p_.threshold); }
  /// x with dof degrees of freedom: the threshold moves to the same tail probability as
  /// params().threshold has for params().dof (Wilson-Hilferty: (x/k)^(1/3) ~ normal).
  bool update(Scalar x, int dof) {
    if (dof != cachedDof_) {
      cachedDof_ = dof;
      cachedThreshold_ = thresholdFor(dof);
    }
    return test(x, cachedThreshold_);
  }

  /// The threshold for dof degrees of freedom (params().threshold for params().dof).
  Scalar thresholdFor(int dof) const {
    if (dof == p_.dof || dof <= 0) return p_.threshold;
    const Scalar c = Scalar(2) / (Scalar(9) * Scalar(dof));
    const Scalar base = Scalar(1) - c + z_ * std::sqrt(c);
    return Scalar(dof) * base * base * base;
  }
  Scalar statistic() const { return last_; }
  void reset() { last_ = Scalar(0); }
  const Params& params() const { return p_; }
  void setParams(const Params& p) {
    p_ = p;
    // the normal quantile z of the threshold at its own dof
    const Scalar c = Scalar(2) / (Scalar(9) * Scalar(p_.dof > 0 ? p_.dof : 1));
    z_ = (std::cbrt(p_.threshold / Scalar(p_.dof > 0 ? p_.dof : 1)) - (Scalar(1) - c)) / std::sqrt(c);
    cachedDof_ = p_.dof;
    cachedThreshold_ = p_.threshold;
  }
  void setThreshold(Scalar t) {
    Params p = p_;
    p.threshold = t;
    setParams(p);
  }

 private:
  bool test(Scalar x, Scalar threshold) {
    last_ = x;
    return !(x <= threshold);  // NaN counts as an anomaly
  }
  Params p_{};
  Scalar z_{0};
  int cachedDof_{0};
  Scalar cachedThreshold_{0};
  Scalar last_{0};
};

}  // namespace mars
