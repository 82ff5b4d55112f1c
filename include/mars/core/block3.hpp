#pragma once
/// @file
/// 3x3 block kernels on column-major storage with a leading dimension: the building blocks
/// of Ekf's covariance propagation for process models that do not declare their Jacobian's block
/// structure (blocks classified at run time). Written out so that -O2 and -Os compilers emit
/// straight-line code; kept out of line (one copy per Scalar, shared by every filter).
/// c is always a local 3x3 block, column-major (c[3 * col + row]).

#include "mars/core/compiler.hpp"

namespace mars::detail {

/// c += a b
template <typename Scalar> MARS_NOINLINE void mac3(const Scalar* a, int la, const Scalar* b, int lb, Scalar* c) {
  const Scalar a00 = a[0], a10 = a[1], a20 = a[2], a01 = a[la], a11 = a[la + 1], a21 = a[la + 2], a02 = a[2 * la],
               a12 = a[2 * la + 1], a22 = a[2 * la + 2];
  const Scalar *b0 = b, *b1 = b + lb, *b2 = b + 2 * lb;
  c[0] += a00 * b0[0] + a01 * b0[1] + a02 * b0[2];
  c[1] += a10 * b0[0] + a11 * b0[1] + a12 * b0[2];
  c[2] += a20 * b0[0] + a21 * b0[1] + a22 * b0[2];
  c[3] += a00 * b1[0] + a01 * b1[1] + a02 * b1[2];
  c[4] += a10 * b1[0] + a11 * b1[1] + a12 * b1[2];
  c[5] += a20 * b1[0] + a21 * b1[1] + a22 * b1[2];
  c[6] += a00 * b2[0] + a01 * b2[1] + a02 * b2[2];
  c[7] += a10 * b2[0] + a11 * b2[1] + a12 * b2[2];
  c[8] += a20 * b2[0] + a21 * b2[1] + a22 * b2[2];
}

/// c += a b^T
template <typename Scalar> MARS_NOINLINE void mac3t(const Scalar* a, int la, const Scalar* b, int lb, Scalar* c) {
  const Scalar a00 = a[0], a10 = a[1], a20 = a[2], a01 = a[la], a11 = a[la + 1], a21 = a[la + 2], a02 = a[2 * la],
               a12 = a[2 * la + 1], a22 = a[2 * la + 2];
  const Scalar b00 = b[0], b10 = b[1], b20 = b[2], b01 = b[lb], b11 = b[lb + 1], b21 = b[lb + 2], b02 = b[2 * lb],
               b12 = b[2 * lb + 1], b22 = b[2 * lb + 2];
  c[0] += a00 * b00 + a01 * b01 + a02 * b02;
  c[1] += a10 * b00 + a11 * b01 + a12 * b02;
  c[2] += a20 * b00 + a21 * b01 + a22 * b02;
  c[3] += a00 * b10 + a01 * b11 + a02 * b12;
  c[4] += a10 * b10 + a11 * b11 + a12 * b12;
  c[5] += a20 * b10 + a21 * b11 + a22 * b12;
  c[6] += a00 * b20 + a01 * b21 + a02 * b22;
  c[7] += a10 * b20 + a11 * b21 + a12 * b22;
  c[8] += a20 * b20 + a21 * b21 + a22 * b22;
}

/// c += s b
template <typename Scalar> MARS_NOINLINE void axpy3(Scalar s, const Scalar* b, int lb, Scalar* c) {
  for (int k = 0; k < 3; ++k, b += lb, c += 3) {
    c[0] += s * b[0];
    c[1] += s * b[1];
    c[2] += s * b[2];
  }
}

/// c += b
template <typename Scalar> MARS_NOINLINE void add3(const Scalar* b, int lb, Scalar* c) {
  for (int k = 0; k < 3; ++k, b += lb, c += 3) {
    c[0] += b[0];
    c[1] += b[1];
    c[2] += b[2];
  }
}

}  // namespace mars::detail
