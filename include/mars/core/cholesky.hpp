#pragma once
/// @file
/// A small fixed-size Cholesky factorisation and forward substitution. Eigen's LLT instantiates its
/// blocked dynamic-size kernels even for tiny matrices, which costs compile time and flash on a
/// flight controller; innovation covariances are at most a few rows, so a plain loop is best.

#include <cmath>

#include <Eigen/Core>

namespace mars {

/// Lower-triangular Cholesky factor L (A = L L^T) of a symmetric matrix, fixed size.
template <typename Scalar, int M> class SmallCholesky {
 public:
  using Matrix = Eigen::Matrix<Scalar, M, M>;

  /// Factorises A; returns false unless A is (numerically) positive definite.
  bool compute(const Matrix& A) {
    using std::sqrt;
    L_.setZero();
    for (int j = 0; j < M; ++j) {
      Scalar d = A(j, j);
      for (int k = 0; k < j; ++k) d -= L_(j, k) * L_(j, k);
      if (!(d > Scalar(0))) return ok_ = false;
      const Scalar ljj = sqrt(d);
      L_(j, j) = ljj;
      for (int i = j + 1; i < M; ++i) {
        Scalar s = A(i, j);
        for (int k = 0; k < j; ++k) s -= L_(i, k) * L_(j, k);
        L_(i, j) = s / ljj;
      }
    }
    return ok_ = true;
  }

  /// L^-1 B (forward substitution), column by column.
  template <int C> Eigen::Matrix<Scalar, M, C> solveLower(const Eigen::Matrix<Scalar, M, C>& B) const {
    Eigen::Matrix<Scalar, M, C> X = B;
    for (int c = 0; c < C; ++c)
      for (int i = 0; i < M; ++i) {
        Scalar s = X(i, c);
        for (int k = 0; k < i; ++k) s -= L_(i, k) * X(k, c);
        X(i, c) = s / L_(i, i);
      }
    return X;
  }

  bool ok() const { return ok_; }
  const Matrix& matrixL() const { return L_; }

 private:
  Matrix L_{Matrix::Zero()};
  bool ok_{false};
};

}  // namespace mars
