#pragma once
/// @file
/// Compile-time contracts (C++17 detection idiom) of the parts a user can plug in, checked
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
///
/// State X (an estimator's state on its manifold, e.g. RseState, ImuNavState):
///   using Scalar;  static constexpr int DoF;             tangent dimension
///   X plus(const Eigen::Matrix<Scalar, DoF, 1>& dx) const;  x [+] dx (the update's retraction)
///   bool allFinite() const;
/// Invariants: plus(0) == x; plus is smooth near 0; an estimator's state also exposes p, v, q
/// and the tangent offsets kPos, kVel, kAtt.
///
/// Process model P for state X (Ekf::predict):
///   using Input;  bool inputFinite(const Input&) const;
///   X propagate(const X& x, const Input& u, Scalar dt, Matrix<DoF, DoF>* F, Matrix<DoF, DoF>* Q) const;
/// Invariants: F = d f / d dx at x (tangent to tangent, the Jacobian testing::checkProcessJacobian
/// checks against finite differences), Q symmetric positive semi-definite, both written whenever
/// the pointers are not null; no allocation, no exception. Optional, for states made of
/// 3-vectors: `static constexpr BlockPattern<DoF/3> kJacobianBlocks = blockPattern(...)` (every
/// block of F it calls zero, identity or scaled must be so, testing::checkJacobianBlocks),
/// kNoiseBlocks (a symmetric BlockPattern: the blocks of Q that may be non-zero), both checked
/// by static_assert, and a sixth argument bool blocksOnly (only those blocks written).
///
/// Measurement model M for state X (Ekf::update, and the estimators' generic update()):
///   static constexpr int Dim;  using Measurement;
///   Matrix<Dim, 1> predict(const X& x, Matrix<Dim, DoF>* H) const;   h(x) and d h / d dx
///   Matrix<Dim, 1> residual(const Measurement& z, const Matrix<Dim, 1>& zHat) const;  z [-] h(x)
///   bool finite(const Measurement& z) const;
/// Invariants: H = d h / d dx at x (testing::checkMeasurementJacobian); residual(z, h(x)) is small
/// when z is near h(x) (wrap angles there). predict may be a template over the state: then one
/// model serves both estimators (Mars::onMeasurement).
///
/// Standard estimator E (MarsConfig::Standard: StandardEstimator, ExternalEstimator, or yours):
///   using State (p, v, q), Covariance;  E(const StandardParams<Scalar>&);
///   Status initialize(int64 tUs, const State&, const Covariance&);
///   Covariance covarianceFrom(const InitSigmas<Scalar>&) const;
///   Status predict(int64 tUs, const ImuSample<Scalar>&);
///   Status updatePositionVelocity(int64 tUs, const Vector3& p, const Vector3& v, Innovation<Scalar, 6>*);
///   Status updateHeading(int64 tUs, Scalar psi);
///   Estimate<Scalar> estimate() const;  bool initialized() const;  Health health() const;
/// Optional: update(tUs, model, z, R, MeasurementChannel&) (needed by Mars::onMeasurement), and
/// clearResetRequest() (an estimator that records hand-backs as requests, as ExternalEstimator).
/// Invariants: a refused call (not accepted()) leaves it untouched; initialize() is the hand-back
/// after an attack, from the resilient estimate.
///
/// Residual generator G (MarsConfig::Residual): G(const ResidualScale<Scalar>&);
///   bool prepare(const ImuPrediction<Scalar>&);  bool ready() const;
///   ImuResidual<Scalar> compute(const Vector3& gyro, const Vector3& accel, const Quaternion* qStandard);
/// Recovery policy R (MarsConfig::Policy): R(const PolicyParams<Scalar>&);
///   PolicyOutput update(int64 tUs, bool alarm, const Estimate<Scalar>& resilient);
///   RecoveryMode mode() const;  void reset();

#include <cstdint>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "mars/core/status.hpp"
#include "mars/detection/input.hpp"

namespace mars {

// the types the contracts name (defined with their components)
template <typename Scalar> struct Estimate;
template <typename Scalar> struct ImuSample;
template <typename Scalar> struct InitSigmas;
template <typename Scalar> struct StandardParams;
template <typename Scalar> struct ImuPrediction;
template <typename Scalar> struct ImuResidual;
template <typename Scalar> struct ResidualScale;
template <typename Scalar> struct PolicyParams;
template <typename Scalar, int M> struct Innovation;
struct PolicyOutput;
enum class Health : unsigned char;
enum class RecoveryMode : unsigned char;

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
struct HasStatisticAndReset<
    D, Scalar, std::void_t<decltype(std::declval<const D&>().statistic()), decltype(std::declval<D&>().reset())>>
    : std::is_convertible<decltype(std::declval<const D&>().statistic()), Scalar> {};

template <typename D, typename Scalar, bool = HasInputKind<D>::value> struct PointDetectorCheck : std::false_type {};
template <typename D, typename Scalar>
struct PointDetectorCheck<D, Scalar, true>
    : std::bool_constant<HasStatisticAndReset<D, Scalar>::value &&
                         (D::kInput == DetectorInput::ChiSquare ? HasUpdate2<D, Scalar>::value
                                                                : HasUpdate1<D, Scalar>::value)> {};

// ---- state, process and measurement models
template <typename X, typename = void> struct StateCheck : std::false_type {};
template <typename X>
struct StateCheck<X, std::void_t<typename X::Scalar, decltype(X::DoF),
                                 decltype(std::declval<const X&>().plus(
                                     std::declval<const Eigen::Matrix<typename X::Scalar, X::DoF, 1>&>())),
                                 decltype(std::declval<const X&>().allFinite())>>
    : std::bool_constant<std::is_same_v<decltype(std::declval<const X&>().plus(
                                            std::declval<const Eigen::Matrix<typename X::Scalar, X::DoF, 1>&>())),
                                        X> &&
                         std::is_convertible_v<decltype(std::declval<const X&>().allFinite()), bool>> {};

template <typename X> using SquareOf = Eigen::Matrix<typename X::Scalar, X::DoF, X::DoF>;

template <typename P, typename X, typename = void> struct ProcessCheck : std::false_type {};
template <typename P, typename X>
struct ProcessCheck<
    P, X,
    std::void_t<typename P::Input,
                decltype(std::declval<const P&>().inputFinite(std::declval<const typename P::Input&>())),
                decltype(std::declval<const P&>().propagate(
                    std::declval<const X&>(), std::declval<const typename P::Input&>(),
                    std::declval<typename X::Scalar>(), std::declval<SquareOf<X>*>(), std::declval<SquareOf<X>*>()))>>
    : std::bool_constant<
          std::is_same_v<decltype(std::declval<const P&>().propagate(
                             std::declval<const X&>(), std::declval<const typename P::Input&>(),
                             std::declval<typename X::Scalar>(), std::declval<SquareOf<X>*>(),
                             std::declval<SquareOf<X>*>())),
                         X> &&
          std::is_convertible_v<
              decltype(std::declval<const P&>().inputFinite(std::declval<const typename P::Input&>())), bool>> {};

template <typename M, typename X> using ValueOf = Eigen::Matrix<typename X::Scalar, M::Dim, 1>;
template <typename M, typename X> using JacobianOf = Eigen::Matrix<typename X::Scalar, M::Dim, X::DoF>;

template <typename M, typename X, typename = void> struct MeasurementCheck : std::false_type {};
template <typename M, typename X>
struct MeasurementCheck<
    M, X,
    std::void_t<decltype(M::Dim), typename M::Measurement,
                decltype(std::declval<const M&>().predict(std::declval<const X&>(), std::declval<JacobianOf<M, X>*>())),
                decltype(std::declval<const M&>().residual(std::declval<const typename M::Measurement&>(),
                                                           std::declval<const ValueOf<M, X>&>())),
                decltype(std::declval<const M&>().finite(std::declval<const typename M::Measurement&>()))>>
    : std::bool_constant<
          std::is_convertible_v<decltype(std::declval<const M&>().predict(std::declval<const X&>(),
                                                                          std::declval<JacobianOf<M, X>*>())),
                                ValueOf<M, X>> &&
          std::is_convertible_v<decltype(std::declval<const M&>().residual(
                                    std::declval<const typename M::Measurement&>(),
                                    std::declval<const ValueOf<M, X>&>())),
                                ValueOf<M, X>> &&
          std::is_convertible_v<
              decltype(std::declval<const M&>().finite(std::declval<const typename M::Measurement&>())), bool>> {};

// ---- pipeline parts
template <typename S> using V3 = Eigen::Matrix<S, 3, 1>;

template <typename E, typename S, typename = void> struct StandardCheck : std::false_type {};
template <typename E, typename S>
struct StandardCheck<
    E, S,
    std::void_t<typename E::State, typename E::Covariance,
                decltype(std::declval<E&>().initialize(std::int64_t{}, std::declval<const typename E::State&>(),
                                                       std::declval<const typename E::Covariance&>())),
                decltype(std::declval<const E&>().covarianceFrom(std::declval<const InitSigmas<S>&>())),
                decltype(std::declval<E&>().predict(std::int64_t{}, std::declval<const ImuSample<S>&>())),
                decltype(std::declval<E&>().updatePositionVelocity(std::int64_t{}, std::declval<const V3<S>&>(),
                                                                   std::declval<const V3<S>&>(),
                                                                   std::declval<Innovation<S, 6>*>())),
                decltype(std::declval<E&>().updateHeading(std::int64_t{}, std::declval<S>())),
                decltype(std::declval<const E&>().estimate()), decltype(std::declval<const E&>().initialized()),
                decltype(std::declval<const E&>().health())>>
    : std::bool_constant<
          std::is_constructible_v<E, const StandardParams<S>&> &&
          std::is_same_v<decltype(std::declval<E&>().initialize(std::int64_t{},
                                                                std::declval<const typename E::State&>(),
                                                                std::declval<const typename E::Covariance&>())),
                         Status> &&
          std::is_same_v<decltype(std::declval<E&>().predict(std::int64_t{}, std::declval<const ImuSample<S>&>())),
                         Status> &&
          std::is_same_v<decltype(std::declval<const E&>().estimate()), Estimate<S>> &&
          std::is_same_v<decltype(std::declval<const E&>().health()), Health>> {};

template <typename G, typename S, typename = void> struct ResidualCheck : std::false_type {};
template <typename G, typename S>
struct ResidualCheck<
    G, S,
    std::void_t<decltype(std::declval<G&>().prepare(std::declval<const ImuPrediction<S>&>())),
                decltype(std::declval<const G&>().ready()),
                decltype(std::declval<G&>().compute(std::declval<const V3<S>&>(), std::declval<const V3<S>&>(),
                                                    std::declval<const Eigen::Quaternion<S>*>()))>>
    : std::bool_constant<
          std::is_constructible_v<G, const ResidualScale<S>&> &&
          std::is_same_v<decltype(std::declval<G&>().compute(std::declval<const V3<S>&>(), std::declval<const V3<S>&>(),
                                                             std::declval<const Eigen::Quaternion<S>*>())),
                         ImuResidual<S>>> {};

template <typename R, typename S, typename = void> struct PolicyCheck : std::false_type {};
template <typename R, typename S>
struct PolicyCheck<
    R, S,
    std::void_t<decltype(std::declval<R&>().update(std::int64_t{}, false, std::declval<const Estimate<S>&>())),
                decltype(std::declval<const R&>().mode()), decltype(std::declval<R&>().reset())>>
    : std::bool_constant<
          std::is_constructible_v<R, const PolicyParams<S>&> &&
          std::is_same_v<decltype(std::declval<R&>().update(std::int64_t{}, false, std::declval<const Estimate<S>&>())),
                         PolicyOutput> &&
          std::is_same_v<decltype(std::declval<const R&>().mode()), RecoveryMode>> {};

}  // namespace detail

/// E can be Mars's standard (IMU-driven) estimator for Scalar.
template <typename E, typename Scalar>
inline constexpr bool isStandardEstimator = detail::StandardCheck<E, Scalar>::value;
/// G can be Mars's residual generator.
template <typename G, typename Scalar>
inline constexpr bool isResidualGenerator = detail::ResidualCheck<G, Scalar>::value;
/// R can be Mars's recovery policy.
template <typename R, typename Scalar> inline constexpr bool isRecoveryPolicy = detail::PolicyCheck<R, Scalar>::value;

/// X meets the state contract (see the file comment).
template <typename X> inline constexpr bool isState = detail::StateCheck<X>::value;
/// P is a process model for state X.
template <typename P, typename X> inline constexpr bool isProcessModel = detail::ProcessCheck<P, X>::value;
/// M is a measurement model for state X.
template <typename M, typename X> inline constexpr bool isMeasurementModel = detail::MeasurementCheck<M, X>::value;

/// D meets the point-detector contract for Scalar (see the file comment).
template <typename D, typename Scalar>
inline constexpr bool isPointDetector = detail::PointDetectorCheck<D, Scalar>::value;

/// D is a point detector Mars can feed from the IMU residual (input Score or ChiSquare).
template <typename D, typename Scalar>
inline constexpr bool isImuResidualDetector = [] {
  if constexpr (isPointDetector<D, Scalar>)
    return D::kInput != DetectorInput::Signed;
  else
    return false;
}();

}  // namespace mars
