#pragma once
/// @file
/// CUSUM point detectors (the point-detector contract is in mars/concepts.hpp).

#include <limits>

#include "mars/detection/input.hpp"

namespace mars {

/// The paper's CUSUM (Alg. 1): S_k = max(0, S_{k-1} + r_{k-1} - b); alpha_k = S_k > lambda, and
/// S_k is reset to 0 on an anomaly. As in the paper the statistic uses the previous residual.
template <typename Scalar> class Cusum {
 public:
  static constexpr DetectorInput kInput = DetectorInput::Score;
  struct Params {
    Scalar b{Scalar(1.5)};     ///< drift: the residual level tolerated without accumulation
    Scalar lambda{Scalar(6)};  ///< threshold
  };
  Cusum() = default;
  explicit Cusum(const Params& p) : p_(p) {}

  bool update(Scalar r) {
    if (!(r == r)) r = std::numeric_limits<Scalar>::infinity();  // NaN: the IMU returns garbage
    const Scalar s = S_ + prev_ - p_.b;
    S_ = s > Scalar(0) ? s : Scalar(0);
    prev_ = r;
    if (S_ > p_.lambda) {
      S_ = Scalar(0);
      return true;
    }
    return false;
  }
  Scalar statistic() const { return S_; }
  void reset() { S_ = prev_ = Scalar(0); }
  const Params& params() const { return p_; }
  void setThreshold(Scalar lambda) { p_.lambda = lambda; }

 private:
  Params p_{};
  Scalar S_{0};
  Scalar prev_{0};
};

/// Two-sided CUSUM on a signed residual (detects shifts of either sign):
/// S+ = max(0, S+ + r - b), S- = max(0, S- - r - b); anomaly when either exceeds lambda.
/// For a signed, zero-mean residual (one axis, an innovation): the IMU residual's score and
/// chi-square are non-negative and sit below their band in clean flight, where the lower side
/// would accumulate, so Mars does not accept it (DetectorInput::Signed).
template <typename Scalar> class TwoSidedCusum {
 public:
  static constexpr DetectorInput kInput = DetectorInput::Signed;
  struct Params {
    Scalar b{Scalar(0.5)};
    Scalar lambda{Scalar(5)};
  };
  TwoSidedCusum() = default;
  explicit TwoSidedCusum(const Params& p) : p_(p) {}

  bool update(Scalar r) {
    if (!(r == r)) r = std::numeric_limits<Scalar>::infinity();
    const Scalar up = hi_ + r - p_.b, down = lo_ - r - p_.b;
    hi_ = up > Scalar(0) ? up : Scalar(0);
    lo_ = down > Scalar(0) ? down : Scalar(0);
    if (hi_ > p_.lambda || lo_ > p_.lambda) {
      hi_ = lo_ = Scalar(0);
      return true;
    }
    return false;
  }
  Scalar statistic() const { return hi_ > lo_ ? hi_ : lo_; }
  void reset() { hi_ = lo_ = Scalar(0); }
  void setThreshold(Scalar lambda) { p_.lambda = lambda; }

 private:
  Params p_{};
  Scalar hi_{0}, lo_{0};
};

}  // namespace mars
