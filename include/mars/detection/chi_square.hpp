#pragma once
/// @file Chi-square point detector: anomaly when the (normalised) statistic exceeds a threshold,
/// e.g. chi2(6) at 99.9% = 22.46 for the six IMU residual axes. Same interface as Cusum.

namespace mars {

template <typename Scalar> class ChiSquareDetector {
 public:
  struct Params {
    Scalar threshold{Scalar(22.46)};
  };
  ChiSquareDetector() = default;
  explicit ChiSquareDetector(const Params& p) : p_(p) {}

  /// x: a chi-square distributed statistic (e.g. ImuResidual::chiSquare or an innovation NIS).
  bool update(Scalar x) {
    last_ = x;
    return !(x <= p_.threshold);  // NaN counts as an anomaly
  }
  Scalar statistic() const { return last_; }
  void reset() { last_ = Scalar(0); }
  void setThreshold(Scalar t) { p_.threshold = t; }

 private:
  Params p_{};
  Scalar last_{0};
};

}  // namespace mars
