#pragma once
/// @file Rolled, run-time-dimension EKF kernels for the size-optimised build (MARS_COMPACT=1).
/// Every filter of one Scalar type shares one out-of-line copy of each kernel, whatever its
/// state dimension, so the flash of the covariance propagation and the updates does not grow with
/// the number of filters and measurement models. They compute what Ekf's fixed-size code
/// computes (same operations, same order of accumulation), with loops instead of unrolled code.
/// Column-major storage throughout: a(i, j) = a[i + j * rows]. No allocation; the caller
/// provides every buffer.

#include <cmath>
#include <limits>
#include <utility>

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

/// Largest state dimension the compact covariance propagation handles.
constexpr int kCompactMaxDim = 18;
/// Most non-zero entries of one row of a process Jacobian for the compact propagation (three
/// general 3x3 blocks).
constexpr int kCompactMaxTerms = 9;

/// dst[r * stride] = (accumulate ? dst[r * stride] : 0) + sum_t coef[t] x[r + col[t] * ld], r < L,
/// with the L sums in registers; returns the sum of the results. The one inner kernel of
/// compactSandwich: each multiply-add is a load and a fused multiply-add, as in unrolled code.
template <typename Scalar, int... R>
inline Scalar compactCombineImpl(int terms, const Scalar* coef, const unsigned char* col, const Scalar* x, int ld,
                                 bool accumulate, Scalar* dst, int stride, std::integer_sequence<int, R...>) {
  Scalar acc[sizeof...(R)];
  if (accumulate) ((acc[R] = dst[R * stride]), ...);
  else ((acc[R] = Scalar(0)), ...);
  for (int t = 0; t < terms; ++t) {
    const Scalar s = coef[t];
    const Scalar* v = x + col[t] * ld;
    ((acc[R] += s * v[R]), ...);
  }
  ((dst[R * stride] = acc[R]), ...);
  return (Scalar(0) + ... + acc[R]);
}
template <typename Scalar, int L>
MARS_NOINLINE Scalar compactCombine(int terms, const Scalar* coef, const unsigned char* col, const Scalar* x, int ld,
                                    bool accumulate, Scalar* dst, int stride) {
  return compactCombineImpl(terms, coef, col, x, ld, accumulate, dst, stride, std::make_integer_sequence<int, L>{});
}
/// compactCombine for a run-time length len (a multiple of 3), in chunks of 6 rows and a last
/// one of 3: two kernel copies in flash, the terms re-read once per chunk.
template <typename Scalar>
Scalar compactCombineN(int len, int terms, const Scalar* coef, const unsigned char* col, const Scalar* x, int ld,
                       bool accumulate, Scalar* dst, int stride) {
  Scalar sum = Scalar(0);
  int r = 0;
  for (; r + 6 <= len; r += 6) sum += compactCombine<Scalar, 6>(terms, coef, col, x + r, ld, accumulate, dst + r * stride, stride);
  if (r < len) sum += compactCombine<Scalar, 3>(terms, coef, col, x + r, ld, accumulate, dst + r * stride, stride);
  return sum;
}

/// o = F P F^T + Q for a state of n / 3 three-vectors (n a multiple of 3, at most
/// kCompactMaxDim; at most kCompactMaxTerms non-zero entries per row of F), F's 3x3 block kinds given (kinds[I * nb + J], row-major like a process
/// model's kJacobianBlocks; blocks declared zero or identity are not read), Q read only on the
/// blocks noise[I * nb + K] marks (all blocks when noise is null). Two passes of one kernel:
/// V = F P row by row (row i of V is column i of P F^T, sum_j F(i, j) P(:, j), from the first
/// column the second pass reads), then the upper block triangle of V F^T + Q column by column
/// (column k = Q(:, k) + sum_j F(k, j) V(:, j)), mirrored. Each term is a column of P or V
/// scaled by one entry of F, summed in registers. v: n x n scratch. Returns the sum of the upper
/// block triangle's columns (a finiteness check).
template <typename Scalar>
MARS_NOINLINE Scalar compactSandwich(int n, const unsigned char* kinds, const bool* noise, const Scalar* f,
                                     const Scalar* p, const Scalar* q, Scalar* v, Scalar* o) {
  const int nb = n / 3;
  // the terms of each row i of F, read once: columns j and coefficients F(i, j) (1 on identity
  // blocks); a row has at most kCompactMaxTerms (three general blocks)
  unsigned char count[kCompactMaxDim], col[kCompactMaxDim][kCompactMaxTerms];
  Scalar coef[kCompactMaxDim][kCompactMaxTerms];
  for (int i = 0; i < n; ++i) {
    const int I = i / 3, c = i % 3;
    int t = 0;
    for (int J = 0; J < nb; ++J) {
      const unsigned char kind = kinds[I * nb + J];
      if (kind == kCompactZero) continue;
      if (kind == kCompactGeneral) {
        for (int j = 3 * J; j < 3 * J + 3; ++j, ++t) col[i][t] = (unsigned char)j, coef[i][t] = f[i + j * n];
      } else {
        const int j = 3 * J + c;
        col[i][t] = (unsigned char)j;
        coef[i][t++] = kind == kCompactIdentity ? Scalar(1) : f[i + j * n];
      }
    }
    count[i] = (unsigned char)t;
  }
  // pass 1: rows of V = F P, columns from 3 * first(I) on, first(I) = the first block column J
  // with F(K, J) != 0 for some K >= I (what the second pass reads of row block I)
  for (int I = 0; I < nb; ++I) {
    int first = nb;
    for (int J = 0; J < nb && first == nb; ++J)
      for (int K = I; K < nb; ++K)
        if (kinds[K * nb + J] != kCompactZero) {
          first = J;
          break;
        }
    const int r0 = 3 * first;
    if (r0 >= n) continue;
    for (int i = 3 * I; i < 3 * I + 3; ++i) {
      compactCombineN(n - r0, count[i], coef[i], col[i], p + r0, n, false, v + i + r0 * n, n);  // V(i, r0..) = row i of F P
    }
  }
  // pass 2: column k of V F^T + Q, rows 0 .. 3K + 2 (the upper block triangle)
  Scalar sum = Scalar(0);
  for (int k = 0; k < n; ++k) {
    const int K = k / 3;
    Scalar* ok = o + k * n;
    const Scalar* qk = q + k * n;
    for (int R = 0; R <= K; ++R) {
      Scalar* d = ok + 3 * R;
      if (!noise || noise[R * nb + K]) d[0] = qk[3 * R], d[1] = qk[3 * R + 1], d[2] = qk[3 * R + 2];
      else d[0] = d[1] = d[2] = Scalar(0);
    }
    sum += compactCombineN(3 * K + 3, count[k], coef[k], col[k], v, n, true, ok, 1);
  }
  for (int j = 0; j < n; ++j)
    for (int i = j + 1; i < n; ++i) o[i + j * n] = o[j + i * n];
  return sum;
}

/// The gain half of Ekf::update (eq. 13) for an m-dimensional measurement of an n-dimensional
/// state: PHt = P H^T over the non-zero entries of H (m x n), S = H P H^T + R (s: R in, S out,
/// symmetrised), L L^T = S, w = L^-1 nu, nis = |w|^2, U = P H^T L^-T, dx = U w, and the posterior
/// variances checked. Returns Ok, Singular (S not positive definite, or a posterior variance not
/// positive and finite), NonFinite (NIS) or Rejected (nis > gate > 0). *innovation is set true
/// once S and nis are valid (also when gated). Buffers: phtU (n x m: P H^T, then U), L (m x m).
template <typename Scalar>
MARS_NOINLINE Status compactGain(int n, int m, const Scalar* H, const Scalar* P, const Scalar* nu, Scalar gate, Scalar* s,
                                 Scalar* L, Scalar* phtU, Scalar* dx, Scalar* nis, bool* innovation) {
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
