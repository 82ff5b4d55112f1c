#pragma once
/// @file
/// Checkers for user models (as Ceres ships for manifolds): a process or measurement model's
/// analytic Jacobian against central finite differences on the state's manifold, and a declared
/// 3x3 block pattern (kJacobianBlocks) against the F the model computes. Test-time code: double
/// precision recommended, no allocation, no exceptions; run them at a few representative states.
///
///   const mars::testing::JacobianReport r = mars::testing::checkProcessJacobian(model, x, u, 0.004);
/// (spell the namespace out in GoogleTest files: after using namespace mars, testing is ambiguous)
///   EXPECT_TRUE(r.ok) << r.row << "," << r.col << ": " << r.maxError;
///
/// The finite differences need the state's minus(): x [-] y, the inverse of plus().

#include <cmath>
#include <type_traits>

#include <Eigen/Core>

#include "mars/concepts.hpp"
#include "mars/estimation/ekf.hpp"

namespace mars::testing {

/// Outcome of a Jacobian check: the worst entry, where it is, and whether it passed.
struct JacobianReport {
  bool ok{true};
  double maxError{0};    ///< largest |analytic - numeric| / max(1, |numeric|)
  int row{-1}, col{-1};  ///< where it occurred (-1: nowhere)
};

/// Options of the checks: the finite-difference step (in tangent units) and the tolerance on the
/// scaled error (see JacobianReport::maxError).
struct JacobianCheckOptions {
  double step{1e-6};
  double tolerance{1e-4};
};

namespace detail {
template <typename A, typename B> void compareInto(const A& analytic, const B& numeric, double tol, JacobianReport& r) {
  for (int i = 0; i < analytic.rows(); ++i)
    for (int j = 0; j < analytic.cols(); ++j) {
      using std::abs;
      const double n = double(numeric(i, j));
      const double e = abs(double(analytic(i, j)) - n) / (abs(n) > 1.0 ? abs(n) : 1.0);
      if (!(e <= r.maxError)) {  // NaN counts as the worst
        r.maxError = e == e ? e : HUGE_VAL;
        r.row = i;
        r.col = j;
      }
    }
  r.ok = r.maxError <= tol;
}
}  // namespace detail

/// F of process model (propagate's Jacobian) at x, u, dt against d/d(dx) [f(x [+] dx) [-] f(x)].
template <typename Process, typename State>
JacobianReport checkProcessJacobian(const Process& model, const State& x, const typename Process::Input& u,
                                    typename State::Scalar dt, const JacobianCheckOptions& o = JacobianCheckOptions{}) {
  static_assert(isProcessModel<Process, State>, "Process must meet the process-model contract (mars/concepts.hpp)");
  using Scalar = typename State::Scalar;
  constexpr int N = State::DoF;
  using Square = Eigen::Matrix<Scalar, N, N>;
  using Tangent = Eigen::Matrix<Scalar, N, 1>;
  Square F, Q, numeric, scratchF, scratchQ;
  const State fx = model.propagate(x, u, dt, &F, &Q);
  for (int j = 0; j < N; ++j) {
    Tangent d = Tangent::Zero();
    d(j) = Scalar(o.step);
    const State xp = model.propagate(x.plus(d), u, dt, &scratchF, &scratchQ);
    const State xm = model.propagate(x.plus(-d), u, dt, &scratchF, &scratchQ);
    numeric.col(j) = (xp.minus(fx) - xm.minus(fx)) / Scalar(2 * o.step);
  }
  JacobianReport r;
  detail::compareInto(F, numeric, o.tolerance, r);
  return r;
}

/// H of measurement model m (predict's Jacobian) at x against finite differences of
/// residual(h(x [+] dx), h(x)), so that angle-valued measurements are compared wrapped.
template <typename Meas, typename State>
JacobianReport checkMeasurementJacobian(const Meas& m, const State& x,
                                        const JacobianCheckOptions& o = JacobianCheckOptions{}) {
  static_assert(isMeasurementModel<Meas, State>, "Meas must meet the measurement-model contract (mars/concepts.hpp)");
  using Scalar = typename State::Scalar;
  constexpr int N = State::DoF, M = Meas::Dim;
  using Tangent = Eigen::Matrix<Scalar, N, 1>;
  Eigen::Matrix<Scalar, M, N> H, numeric;
  const Eigen::Matrix<Scalar, M, 1> hx = m.predict(x, &H);
  for (int j = 0; j < N; ++j) {
    Tangent d = Tangent::Zero();
    d(j) = Scalar(o.step);
    const Eigen::Matrix<Scalar, M, 1> hp = m.predict(x.plus(d), nullptr);
    const Eigen::Matrix<Scalar, M, 1> hm = m.predict(x.plus(-d), nullptr);
    // residual(z, zHat) is z [-] zHat: the wrapped difference of two predictions
    numeric.col(j) = (m.residual(hp, hx) - m.residual(hm, hx)) / Scalar(2 * o.step);
  }
  JacobianReport r;
  detail::compareInto(H, numeric, o.tolerance, r);
  return r;
}

/// Outcome of a block-pattern check: the first block of F (or of Q) that breaks its
/// declared kind.
struct BlockPatternReport {
  bool ok{true};
  bool noise{false};               ///< the offending block is one of Q (kNoiseBlocks), not of F
  int blockRow{-1}, blockCol{-1};  ///< the offending 3x3 block (-1: none)
  BlockKind declared{BlockKind::General};
};

/// The F a process model computes at x, u, dt has the 3x3 block kinds its kJacobianBlocks
/// declares (zero, identity, scaled identity), and Q is zero where its kNoiseBlocks (if any)
/// says so: the filter reads only the declared blocks, so a wrong declaration silently drops
/// terms of the covariance propagation.
template <typename Process, typename State>
BlockPatternReport checkJacobianBlocks(const Process& model, const State& x, const typename Process::Input& u,
                                       typename State::Scalar dt) {
  static_assert(isProcessModel<Process, State>, "Process must meet the process-model contract (mars/concepts.hpp)");
  static_assert(::mars::detail::HasJacobianBlocks<Process>::value, "Process declares no kJacobianBlocks");
  using Scalar = typename State::Scalar;
  constexpr int N = State::DoF;
  static_assert(N % 3 == 0, "block patterns describe states made of 3-vectors");
  static_assert(::mars::detail::validJacobianBlocks<Process, N / 3>(),
                "kJacobianBlocks must be a valid BlockPattern<DoF/3> (blockPattern rows of 0 I S G)");
  static_assert(::mars::detail::validNoiseBlocks<Process, N / 3>(),
                "kNoiseBlocks must be a valid, symmetric BlockPattern<DoF/3> (blockPattern rows of 0 G)");
  Eigen::Matrix<Scalar, N, N> F, Q;
  model.propagate(x, u, dt, &F, &Q);  // the dense form: every block written
  using Block = Eigen::Matrix<Scalar, 3, 3>;
  BlockPatternReport r;
  const auto fail = [&r](bool noise, int I, int K, BlockKind kind) {
    r.ok = false;
    r.noise = noise;
    r.blockRow = I;
    r.blockCol = K;
    r.declared = kind;
  };
  for (int I = 0; I < N / 3 && r.ok; ++I)
    for (int K = 0; K < N / 3 && r.ok; ++K) {
      const Block b = F.template block<3, 3>(3 * I, 3 * K);
      const BlockKind kind = Process::kJacobianBlocks(I, K);
      bool good = true;
      if (kind == BlockKind::Zero)
        good = b.isZero(Scalar(0));
      else if (kind == BlockKind::Identity)
        good = b == Block::Identity();
      else if (kind == BlockKind::Scaled)
        good = b == b(0, 0) * Block::Identity();
      if (!good) fail(false, I, K, kind);
      if constexpr (::mars::detail::HasNoiseBlocks<Process>::value) {
        if (r.ok && Process::kNoiseBlocks.zero(I, K) && !Q.template block<3, 3>(3 * I, 3 * K).isZero(Scalar(0)))
          fail(true, I, K, BlockKind::Zero);
      }
    }
  return r;
}

}  // namespace mars::testing
