#pragma once
/// @file
/// Rolled, run-time-dimension EKF kernels for the size-optimised build (MARS_COMPACT=1).
/// Every filter of one Scalar type shares one out-of-line copy of each kernel, whatever its
/// state dimension, so the flash of the covariance propagation and the updates does not grow with
/// the number of filters and measurement models. They give what Ekf's fixed-size code gives, to
/// rounding: the update and reset run the same operations in the same order, the propagation
/// forms the upper triangle from V = F P where the fixed-size code forms the lower one from P F^T.
/// Column-major storage throughout: a(i, j) = a[i + j * rows]. No allocation; the caller
/// provides every buffer.

#include <cmath>
#include <limits>

#include "mars/core/compiler.hpp"
#include "mars/core/status.hpp"

namespace mars::detail {

/// Block kinds as in ekf.hpp's BlockKind (kept as plain values: this header stands alone).
enum : unsigned char { kCompactZero = 0, kCompactIdentity = 1, kCompactScaled = 2, kCompactGeneral = 3 };

/// a <- identity (n x n).
template <typename Scalar> MARS_NOINLINE void compactIdentity(int n, Scalar* a) {
  for (int k = 0; k < n * n; ++k) a[k] = Scalar(0);
  for (int k = 0; k < n; ++k) a[k * (n + 1)] = Scalar(1);
}

/// a <- (a + a^T) / 2 in place (m x m).
template <typename Scalar> MARS_NOINLINE void compactSymmetrise(int m, Scalar* a) {
  for (int j = 0; j < m; ++j)
    for (int i = j + 1; i < m; ++i) a[i + j * m] = a[j + i * m] = Scalar(0.5) * (a[i + j * m] + a[j + i * m]);
}

/// Lower Cholesky factor L of a symmetric m x m matrix a (L's upper triangle zeroed); false
/// unless a is numerically positive definite. As SmallCholesky::compute.
template <typename Scalar> MARS_NOINLINE bool compactCholesky(int m, const Scalar* a, Scalar* L) {
  using std::sqrt;
  for (int k = 0; k < m * m; ++k) L[k] = Scalar(0);
  for (int j = 0; j < m; ++j) {
    Scalar d = a[j + j * m];
    for (int k = 0; k < j; ++k) d -= L[j + k * m] * L[j + k * m];
    if (!(d > Scalar(0))) return false;
    const Scalar ljj = sqrt(d);
    L[j + j * m] = ljj;
    for (int i = j + 1; i < m; ++i) {
      Scalar s = a[i + j * m];
      for (int k = 0; k < j; ++k) s -= L[i + k * m] * L[j + k * m];
      L[i + j * m] = s / ljj;
    }
  }
  return true;
}

/// y_t[k] (+)= sum_s A(t, s) x_s[k] for t, s < 3 and k < len, where x_s[k] = x[k * xStep + s * xSep],
/// y_t[k] = y[k * yStep + t * ySep] and A(t, s) = a[t + s * lda]; with diag, A = a[0] I. With
/// acc false y is overwritten. The one kernel of compactSandwich: a 3x3 block of F held in
/// registers against a panel of three rows or columns, so each multiply-add costs a load at most.
template <typename Scalar>
MARS_NOINLINE void compactPanel(int len, const Scalar* a, int lda, bool diag, const Scalar* x, int xStep, int xSep,
                                Scalar* y, int yStep, int ySep, bool acc) {
  const Scalar *x0 = x, *x1 = x + xSep, *x2 = x + 2 * xSep;
  Scalar *y0 = y, *y1 = y + ySep, *y2 = y + 2 * ySep;
  if (diag) {
    const Scalar s = a[0];
    for (int k = 0; k < len; ++k, x0 += xStep, x1 += xStep, x2 += xStep, y0 += yStep, y1 += yStep, y2 += yStep) {
      const Scalar u0 = s * *x0, u1 = s * *x1, u2 = s * *x2;
      if (acc)
        *y0 += u0, *y1 += u1, *y2 += u2;
      else
        *y0 = u0, *y1 = u1, *y2 = u2;
    }
    return;
  }
  const Scalar a00 = a[0], a10 = a[1], a20 = a[2], a01 = a[lda], a11 = a[lda + 1], a21 = a[lda + 2], a02 = a[2 * lda],
               a12 = a[2 * lda + 1], a22 = a[2 * lda + 2];
  for (int k = 0; k < len; ++k, x0 += xStep, x1 += xStep, x2 += xStep, y0 += yStep, y1 += yStep, y2 += yStep) {
    const Scalar u0 = *x0, u1 = *x1, u2 = *x2;
    Scalar v0 = acc ? *y0 : Scalar(0), v1 = acc ? *y1 : Scalar(0), v2 = acc ? *y2 : Scalar(0);
    v0 += a00 * u0 + a01 * u1 + a02 * u2;
    v1 += a10 * u0 + a11 * u1 + a12 * u2;
    v2 += a20 * u0 + a21 * u1 + a22 * u2;
    *y0 = v0, *y1 = v1, *y2 = v2;
  }
}

/// o = F P F^T + Q for a state of n / 3 three-vectors (n a multiple of 3), F's 3x3 block kinds given (kinds[I * nb + J], row-major like a process
/// model's kJacobianBlocks; blocks declared zero or identity are not read), Q read only on the
/// blocks noise[I * nb + K] marks non-zero (all blocks when noise is null). Two passes of compactPanel,
/// one call per non-zero block of F: row blocks of V = F P (v: n x n scratch), from the first
/// column the second pass reads, then the upper block triangle of V F^T + Q, mirrored: exactly
/// symmetric. Returns the sum of the upper triangle (a finiteness check).
template <typename Scalar>
MARS_NOINLINE Scalar compactSandwich(int n, const unsigned char* kinds, const unsigned char* noise, const Scalar* f,
                                     const Scalar* p, const Scalar* q, Scalar* v, Scalar* o) {
  const int nb = n / 3;
  const Scalar one = Scalar(1);
  // pass 1: V(3I.., r0..) = sum_J F(I, J) P(J, r0..), r0 = 3 * the first block column J with
  // F(K, J) != 0 for some K >= I (what pass 2 reads of row block I)
  for (int I = 0; I < nb; ++I) {
    int first = nb;
    for (int J = 0; J < nb && first == nb; ++J)
      for (int K = I; K < nb; ++K)
        if (kinds[K * nb + J] != kCompactZero) {
          first = J;
          break;
        }
    const int r0 = 3 * first, len = n - r0;
    bool acc = false;
    for (int J = 0; J < nb && len > 0; ++J) {
      const unsigned char kind = kinds[I * nb + J];
      if (kind == kCompactZero) continue;
      const Scalar* a = kind == kCompactIdentity ? &one : f + 3 * I + 3 * J * n;
      compactPanel(len, a, n, kind != kCompactGeneral, p + 3 * J + r0 * n, n, 1, v + 3 * I + r0 * n, n, 1, acc);
      acc = true;
    }
    if (!acc)  // a zero row block of F
      for (int c = r0; c < n; ++c) v[3 * I + c * n] = v[3 * I + 1 + c * n] = v[3 * I + 2 + c * n] = Scalar(0);
  }
  // pass 2: O(0..3K+2, 3K..3K+2) = Q + sum_J V(0..3K+2, J) F(K, J)^T
  for (int K = 0; K < nb; ++K) {
    for (int c = 3 * K; c < 3 * K + 3; ++c)
      for (int R = 0; R <= K; ++R) {
        const bool withQ = !noise || noise[R * nb + K] != kCompactZero;
        for (int r = 3 * R; r < 3 * R + 3; ++r) o[r + c * n] = withQ ? q[r + c * n] : Scalar(0);
      }
    for (int J = 0; J < nb; ++J) {
      const unsigned char kind = kinds[K * nb + J];
      if (kind == kCompactZero) continue;
      const Scalar* a = kind == kCompactIdentity ? &one : f + 3 * K + 3 * J * n;
      compactPanel(3 * K + 3, a, n, kind != kCompactGeneral, v + 3 * J * n, 1, n, o + 3 * K * n, 1, n, true);
    }
  }
  // mirror the upper triangle, summing it
  Scalar sum = Scalar(0);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i <= j; ++i) {
      const Scalar x = o[i + j * n];
      sum += x;
      o[j + i * n] = x;
    }
  return sum;
}

/// The gain half of Ekf::update (eq. 13) for an m-dimensional measurement of an n-dimensional
/// state: PHt = P H^T over the non-zero entries of H (m x n), S = H P H^T + R (s: R in, S out,
/// symmetrised), L L^T = S, w = L^-1 nu, nis = |w|^2, U = P H^T L^-T, dx = U w, and the posterior
/// variances checked. Returns Ok, Singular (S not positive definite, or a posterior variance not
/// positive and finite), NonFinite (NIS) or Rejected (nis > gate > 0). *innovation is set true
/// once S and nis are valid (also when gated). Buffers: phtU (n x m: P H^T, then U), L (m x m).
template <typename Scalar>
MARS_NOINLINE Status compactGain(int n, int m, const Scalar* H, const Scalar* P, const Scalar* nu, Scalar gate,
                                 Scalar* s, Scalar* L, Scalar* phtU, Scalar* dx, Scalar* nis, bool* innovation) {
  *innovation = false;
  for (int k = 0; k < n * m; ++k) phtU[k] = Scalar(0);
  for (int r = 0; r < m; ++r)
    for (int j = 0; j < n; ++j) {
      const Scalar h = H[r + j * m];
      if (h != Scalar(0))
        for (int i = 0; i < n; ++i) phtU[i + r * n] += P[i + j * n] * h;
    }
  for (int r = 0; r < m; ++r)
    for (int j = 0; j < n; ++j) {
      const Scalar h = H[r + j * m];
      if (h != Scalar(0))
        for (int k = 0; k < m; ++k) s[r + k * m] += h * phtU[j + k * n];
    }
  compactSymmetrise(m, s);
  if (!compactCholesky(m, s, L)) return Status::Singular;
  Scalar w[8];  // L^-1 nu; measurements have at most 8 rows here (checked by the caller)
  Scalar sq = Scalar(0);
  for (int i = 0; i < m; ++i) {
    Scalar v = nu[i];
    for (int k = 0; k < i; ++k) v -= L[i + k * m] * w[k];
    w[i] = v / L[i + i * m];
    sq += w[i] * w[i];
  }
  *nis = sq;
  *innovation = true;
  if (!(sq == sq)) return Status::NonFinite;
  if (gate > Scalar(0) && sq > gate) return Status::Rejected;
  for (int i = 0; i < n; ++i) dx[i] = Scalar(0);
  for (int r = 0; r < m; ++r) {
    const Scalar inv = Scalar(1) / L[r + r * m];
    Scalar* ur = phtU + r * n;
    for (int k = 0; k < r; ++k) {
      const Scalar lrk = L[r + k * m];
      const Scalar* uk = phtU + k * n;
      for (int i = 0; i < n; ++i) ur[i] -= uk[i] * lrk;
    }
    const Scalar wr = w[r];
    for (int i = 0; i < n; ++i) {
      ur[i] *= inv;
      dx[i] += ur[i] * wr;
    }
  }
  for (int i = 0; i < n; ++i) {
    Scalar var = P[i + i * n];
    for (int r = 0; r < m; ++r) var -= phtU[i + r * n] * phtU[i + r * n];
    if (!(var > Scalar(0)) || !(var <= std::numeric_limits<Scalar>::max())) return Status::Singular;
  }
  return Status::Ok;
}

/// P <- P - U U^T (U: n x m) on the upper triangle, then mirrored: exactly symmetric.
template <typename Scalar> MARS_NOINLINE void compactDowndate(int n, int m, const Scalar* U, Scalar* P) {
  for (int j = 0; j < n; ++j)
    for (int r = 0; r < m; ++r) {
      const Scalar ujr = U[j + r * n];
      for (int i = 0; i <= j; ++i) P[i + j * n] -= U[i + r * n] * ujr;
    }
  for (int j = 0; j < n; ++j)
    for (int i = j + 1; i < n; ++i) P[i + j * n] = P[j + i * n];
}

}  // namespace mars::detail
