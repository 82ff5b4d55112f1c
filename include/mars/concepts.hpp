#pragma once
/// @file Compile-time contracts (C++17 detection idiom) of the parts a user can plug in, checked
/// with a one-line static_assert where each is used.
///
/// Point detector D (Mars's Point; any type, e.g. Cusum, ChiSquareDetector):
///   static constexpr DetectorInput kInput;     the statistic it consumes (detection/input.hpp)
///   bool update(Scalar r);                     kInput Score or Signed: feeds one value,
///   bool update(Scalar chiSquare, int dof);    kInput ChiSquare: returns the point anomaly
///   Scalar statistic() const;  void reset();
/// Invariants: update() never allocates or throws; a NaN input is an anomaly (a NaN sample and
/// IMU silence reach the detector as NaN); reset() returns it to its state after construction.
/// Mars accepts a point detector whose input is Score or ChiSquare.

#include <type_traits>
#include <utility>

#include "mars/detection/input.hpp"

namespace mars {
namespace detail {

template <typename D, typename = void> struct HasInputKind : std::false_type {};
template <typename D>
struct HasInputKind<D, std::void_t<decltype(D::kInput)>>
    : std::is_same<std::remove_cv_t<decltype(D::kInput)>, DetectorInput> {};

template <typename D, typename Scalar, typename = void> struct HasUpdate1 : std::false_type {};
template <typename D, typename Scalar>
struct HasUpdate1<D, Scalar, std::void_t<decltype(std::declval<D&>().update(std::declval<Scalar>()))>>
    : std::is_convertible<decltype(std::declval<D&>().update(std::declval<Scalar>())), bool> {};

template <typename D, typename Scalar, typename = void> struct HasUpdate2 : std::false_type {};
template <typename D, typename Scalar>
struct HasUpdate2<D, Scalar, std::void_t<decltype(std::declval<D&>().update(std::declval<Scalar>(), 0))>>
    : std::is_convertible<decltype(std::declval<D&>().update(std::declval<Scalar>(), 0)), bool> {};

template <typename D, typename Scalar, typename = void> struct HasStatisticAndReset : std::false_type {};
template <typename D, typename Scalar>
struct HasStatisticAndReset<D, Scalar,
                            std::void_t<decltype(std::declval<const D&>().statistic()), decltype(std::declval<D&>().reset())>>
    : std::is_convertible<decltype(std::declval<const D&>().statistic()), Scalar> {};

template <typename D, typename Scalar, bool = HasInputKind<D>::value> struct PointDetectorCheck : std::false_type {};
template <typename D, typename Scalar>
struct PointDetectorCheck<D, Scalar, true>
    : std::bool_constant<HasStatisticAndReset<D, Scalar>::value &&
                         (D::kInput == DetectorInput::ChiSquare ? HasUpdate2<D, Scalar>::value
                                                                : HasUpdate1<D, Scalar>::value)> {};

}  // namespace detail

/// D meets the point-detector contract for Scalar (see the file comment).
template <typename D, typename Scalar> inline constexpr bool isPointDetector = detail::PointDetectorCheck<D, Scalar>::value;

/// D is a point detector Mars can feed from the IMU residual (input Score or ChiSquare).
template <typename D, typename Scalar> inline constexpr bool isImuResidualDetector = [] {
  if constexpr (isPointDetector<D, Scalar>) return D::kInput != DetectorInput::Signed;
  else return false;
}();

}  // namespace mars
