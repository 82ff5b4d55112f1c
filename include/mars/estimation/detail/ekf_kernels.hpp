#pragma once
/// @file
/// The EKF's covariance kernels (detail of ekf.hpp): F P F^T + Q for process models that declare
/// their 3x3 block structure (column form, compile-time pattern), the run-time-classified 3x3
/// block and element forms for the others, and the symmetrisation; plus the block-pattern
/// vocabulary (BlockKind) and the traits that read a model's declarations.

#include <array>
#include <cstddef>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "mars/core/block3.hpp"
#include "mars/core/compiler.hpp"
#include "mars/estimation/detail/compact_kernels.hpp"

namespace mars {

/// Kind of a 3x3 block of a Jacobian.
enum class BlockKind : unsigned char {
  Zero = 0,      ///< all zeros (not read)
  Identity = 1,  ///< exactly the identity
  Scaled = 2,    ///< s * I, s read from the block's (0, 0) entry
  General = 3    ///< anything
};

static_assert(int(BlockKind::Zero) == int(detail::kCompactZero) &&
                  int(BlockKind::Identity) == int(detail::kCompactIdentity) &&
                  int(BlockKind::Scaled) == int(detail::kCompactScaled) &&
                  int(BlockKind::General) == int(detail::kCompactGeneral),
              "the compact kernels read BlockKind values");

/// The 3x3 block structure of a B x B block matrix, a compile-time constant: a process model's
/// kJacobianBlocks (the kind of each block of F) and kNoiseBlocks (which blocks of Q are not
/// zero). Written with blockPattern(), one string per block row.
template <int B> struct BlockPattern {
  static constexpr int kBlocks = B;
  unsigned char kinds[B][B]{};  ///< BlockKind values, row-major (the compact kernels read them)
  bool valid{true};             ///< every character was one of 0 . I S G and every row had B of them

  constexpr BlockKind operator()(int i, int j) const { return BlockKind(kinds[i][j]); }
  constexpr bool zero(int i, int j) const { return kinds[i][j] == (unsigned char)BlockKind::Zero; }
  constexpr const unsigned char* data() const { return &kinds[0][0]; }
  /// Zero and non-zero blocks mirror each other (a covariance's pattern must).
  constexpr bool symmetric() const {
    for (int i = 0; i < B; ++i)
      for (int j = 0; j < B; ++j)
        if (zero(i, j) != zero(j, i)) return false;
    return true;
  }
};

/// A BlockPattern from its block rows, e.g. blockPattern("IS00", "0GG0", "00GG", "000G"):
/// '0' or '.' zero, 'I' identity, 'S' scaled identity, 'G' general. A wrong character or row
/// length makes the pattern invalid, which the EKF's static_assert reports.
template <std::size_t L, typename... Rows>
constexpr BlockPattern<int(sizeof...(Rows)) + 1> blockPattern(const char (&first)[L], const Rows&... rest) {
  constexpr int B = int(sizeof...(Rows)) + 1;
  BlockPattern<B> p{};
  const char* rows[B] = {first, rest...};
  constexpr bool lengths = L == std::size_t(B) + 1 && ((sizeof(Rows) == L) && ...);
  p.valid = lengths;
  for (int i = 0; i < B && p.valid; ++i)
    for (int j = 0; j < B; ++j) {
      const char c = rows[i][j];
      const BlockKind k = c == 'I'   ? BlockKind::Identity
                          : c == 'S' ? BlockKind::Scaled
                          : c == 'G' ? BlockKind::General
                                     : BlockKind::Zero;
      if (k == BlockKind::Zero && c != '0' && c != '.') p.valid = false;
      p.kinds[i][j] = (unsigned char)k;
    }
  return p;
}

namespace detail {
template <typename P, typename = void> struct HasJacobianBlocks : std::false_type {};
template <typename P> struct HasJacobianBlocks<P, std::void_t<decltype(P::kJacobianBlocks)>> : std::true_type {};
template <typename P, typename S, typename C, typename = void> struct WritesBlocksOnly : std::false_type {};
template <typename P, typename S, typename C>
struct WritesBlocksOnly<P, S, C,
                        std::void_t<decltype(std::declval<const P&>().propagate(
                            std::declval<const S&>(), std::declval<const typename P::Input&>(),
                            std::declval<typename S::Scalar>(), std::declval<C*>(), std::declval<C*>(), true))>>
    : std::true_type {};
template <typename P, typename = void> struct HasNoiseBlocks : std::false_type {};
template <typename P> struct HasNoiseBlocks<P, std::void_t<decltype(P::kNoiseBlocks)>> : std::true_type {};

/// A declared Jacobian pattern is a valid BlockPattern<B>.
template <typename P, int B> constexpr bool validJacobianBlocks() {
  if constexpr (!HasJacobianBlocks<P>::value) {
    return true;
  } else {
    using T = std::remove_cv_t<std::remove_reference_t<decltype(P::kJacobianBlocks)>>;
    if constexpr (!std::is_same_v<T, BlockPattern<B>>)
      return false;
    else
      return P::kJacobianBlocks.valid;
  }
}
/// A declared noise pattern is a valid, symmetric BlockPattern<B>.
template <typename P, int B> constexpr bool validNoiseBlocks() {
  if constexpr (!HasNoiseBlocks<P>::value) {
    return true;
  } else {
    using T = std::remove_cv_t<std::remove_reference_t<decltype(P::kNoiseBlocks)>>;
    if constexpr (!std::is_same_v<T, BlockPattern<B>>)
      return false;
    else
      return P::kNoiseBlocks.valid && P::kNoiseBlocks.symmetric();
  }
}
}  // namespace detail

namespace detail {

/// Covariance kernels of Ekf<State> for tangent dimension N.
template <typename Scalar, int N> struct EkfKernels {
  using Covariance = Eigen::Matrix<Scalar, N, N>;
  /// 3x3 block kinds of a Jacobian (see BlockKind), N/3 x N/3; used when N is a multiple of 3.
  using BlockKinds = std::array<std::array<BlockKind, (N % 3 == 0 ? N / 3 : 1)>, (N % 3 == 0 ? N / 3 : 1)>;

  /// A P A^T for a symmetric P, exactly symmetric, skipping the zeros of A: the Jacobians here
  /// are identity plus a few blocks (F) or identity plus a few dense columns (I - K H). States
  /// made of 3-vectors go block by block (3x3 blocks classified zero / identity / general, fixed
  /// size products: no index arrays in the inner loops); others element by element.
  static Covariance sandwich(const Covariance& A, const Covariance& P) {
    if constexpr (N % 3 == 0)
      return sandwichBlocks(A, P);
    else
      return sandwichElements(A, P);
  }

  // ---- Covariance propagation for process models that declare kJacobianBlocks, in column
  // form. The block structure is a compile-time constant: no test of a block kind at run time,
  // row blocks of F that are the identity alone are not multiplied, and Q is read only on the
  // blocks kNoiseBlocks declares. W = P F^T is formed column by column as sums of columns of P
  // (P is symmetric, so column i of W is row i of F P), then the lower block triangle of F W
  // column by column, each 3-row block of a column in its own accumulator (a long one summed
  // into at 3-row offsets splits SIMD packets, stays in memory and stalls on store forwarding:
  // 1.4x slower on x86). Every inner operation is a fixed-length contiguous axpy into a register
  // accumulator: packets where Eigen vectorises (SSE, AVX, NEON), straight-line multiply-adds on
  // scalar FPUs. Inlined into the flattened predict, it was the fastest form measured on x86 and
  // the Cortex-M7 alike (3x3 block kernels out of line took 1.4x the instructions on the M7).
  static constexpr int kB = N % 3 == 0 ? N / 3 : 1;

  /// Row block I of F is the identity block alone, so (F P)_I = P_I.
  template <typename Pr> static constexpr bool identityRow(int I) {
    for (int J = 0; J < kB; ++J)
      if (Pr::kJacobianBlocks(I, J) != (J == I ? BlockKind::Identity : BlockKind::Zero)) return false;
    return true;
  }
  template <typename Pr> static constexpr bool noiseBlock(int I, int K) {
    if constexpr (HasNoiseBlocks<Pr>::value)
      return !Pr::kNoiseBlocks.zero(I, K);
    else
      return (void)I, (void)K, true;
  }
  /// Block (I, J) of F P is read by the second product: F(K, J) != 0 for some K >= I.
  template <typename Pr> static constexpr bool neededFp(int I, int J) {
    for (int K = I; K < kB; ++K)
      if (!Pr::kJacobianBlocks.zero(K, J)) return true;
    return false;
  }
  template <int L> using Seg = Eigen::Map<Eigen::Matrix<Scalar, L, 1>>;
  template <int L> using ConstSeg = Eigen::Map<const Eigen::Matrix<Scalar, L, 1>>;
  /// First block column of row block I of F P that the second product reads.
  template <typename Pr> static constexpr int firstNeeded(int I) {
    for (int J = 0; J < kB; ++J)
      if (neededFp<Pr>(I, J)) return J;
    return kB;
  }
  template <int L> using Vec = Eigen::Matrix<Scalar, L, 1>;
  /// w += F(i, 3K..3K+2) P(r0.., 3K..3K+2)^T for one block K of row i of F (fRow = &F(i, 0)).
  template <BlockKind Kind, int Len>
  static void wTerm(const Scalar* fRow, const Scalar* p, int k0, int c, Vec<Len>& w) {
    if constexpr (Kind == BlockKind::Identity)
      w += ConstSeg<Len>(p + (k0 + c) * N);
    else if constexpr (Kind == BlockKind::Scaled)
      w += fRow[(k0 + c) * N] * ConstSeg<Len>(p + (k0 + c) * N);
    else if constexpr (Kind == BlockKind::General)
      for (int t = 0; t < 3; ++t) w += fRow[(k0 + t) * N] * ConstSeg<Len>(p + (k0 + t) * N);
  }
  /// Column i = 3 I + c of W = P F^T, rows from block firstNeeded(I) on.
  template <typename Pr, int I, int... K>
  static void wColumn(const Scalar* MARS_RESTRICT f, const Scalar* MARS_RESTRICT p, Scalar* MARS_RESTRICT w, int c,
                      std::integer_sequence<int, K...>) {
    constexpr int r0 = 3 * firstNeeded<Pr>(I), len = N - r0;
    if constexpr (len > 0 && !identityRow<Pr>(I)) {
      const int i = 3 * I + c;
      Vec<len> acc = Vec<len>::Zero();  // in registers; stored once
      (wTerm<Pr::kJacobianBlocks(I, K), len>(f + i, p + r0, 3 * K, c, acc), ...);
      Seg<len>(w + i * N + r0) = acc;
    }
  }
  /// Adds block (K, J) of F times column i of W (b) to row block K of the output column. Each
  /// row block has its own 3-vector accumulator: sums into 3-row segments of one long vector at
  /// odd offsets would split its packets and keep it in memory (store-forwarding stalls on x86).
  template <typename Pr, int I, int J, int K> static void outTerm(const Scalar* f, const Scalar* b, Vec<3>& acc) {
    constexpr BlockKind kind = Pr::kJacobianBlocks(K, J);
    if constexpr (K >= I && kind == BlockKind::Identity) {
      acc += ConstSeg<3>(b + 3 * J);
    } else if constexpr (K >= I && kind == BlockKind::Scaled) {
      acc += f[3 * J * N + 3 * K] * ConstSeg<3>(b + 3 * J);
    } else if constexpr (K >= I && kind == BlockKind::General) {
      for (int t = 0; t < 3; ++t) acc += b[3 * J + t] * ConstSeg<3>(f + (3 * J + t) * N + 3 * K);
    }
  }
  /// Row block K (>= I) of column i of F W + Q, stored; returns its sum.
  template <typename Pr, int I, int K, int... J>
  static Scalar outBlock(const Scalar* MARS_RESTRICT f, const Scalar* MARS_RESTRICT b, const Scalar* MARS_RESTRICT q,
                         Scalar* MARS_RESTRICT o, std::integer_sequence<int, J...>) {
    if constexpr (K < I) {
      return Scalar(0);
    } else {
      Vec<3> acc;
      if constexpr (noiseBlock<Pr>(K, I))
        acc = ConstSeg<3>(q + 3 * K);
      else
        acc.setZero();
      (outTerm<Pr, I, J, K>(f, b, acc), ...);
      Seg<3>(o + 3 * K) = acc;
      return acc.sum();
    }
  }
  /// Column i = 3 I + c of F W + Q from row block I down; returns its sum.
  template <typename Pr, int I, int... K>
  static Scalar outColumn(const Scalar* MARS_RESTRICT f, const Scalar* MARS_RESTRICT b, const Scalar* MARS_RESTRICT q,
                          Scalar* MARS_RESTRICT o, int c, std::integer_sequence<int, K...>) {
    const int i = 3 * I + c;
    constexpr auto seq = std::make_integer_sequence<int, kB>{};
    return (Scalar(0) + ... + outBlock<Pr, I, K>(f, b + i * N, q + i * N, o + i * N, seq));
  }
  /// Upper triangle from the lower one: off-diagonal blocks as fixed 3x3 transposes.
  template <int L> static void mirrorBlock(Covariance& out) {
    constexpr int I = L / kB, K = L % kB;
    if constexpr (K > I) {
      out.template block<3, 3>(3 * I, 3 * K) = out.template block<3, 3>(3 * K, 3 * I).transpose();
    } else if constexpr (K == I) {
      out(3 * I, 3 * I + 1) = out(3 * I + 1, 3 * I);
      out(3 * I, 3 * I + 2) = out(3 * I + 2, 3 * I);
      out(3 * I + 1, 3 * I + 2) = out(3 * I + 2, 3 * I + 1);
    }
  }
  template <int... L> static void mirror(Covariance& out, std::integer_sequence<int, L...>) {
    (mirrorBlock<L>(out), ...);
  }
  template <typename Pr, int... I>
  static Scalar columnBlocks(const Scalar* MARS_RESTRICT f, const Scalar* MARS_RESTRICT p,
                             const Scalar* MARS_RESTRICT q, Scalar* MARS_RESTRICT w, Scalar* MARS_RESTRICT o,
                             std::integer_sequence<int, I...>) {
    constexpr auto seq = std::make_integer_sequence<int, kB>{};
    for (int c = 0; c < 3; ++c) (wColumn<Pr, I>(f, p, w, c, seq), ...);
    Scalar sum = Scalar(0);
    for (int c = 0; c < 3; ++c)
      sum += (Scalar(0) + ... + outColumn<Pr, I>(f, identityRow<Pr>(I) ? p : w, q, o, c, seq));
    return sum;
  }
  /// out = F P F^T + Q in column form (see above); returns the sum of the lower triangle's columns.
  template <typename Pr>
  static Scalar columnSandwich(const Covariance& F, const Covariance& P, const Covariance& Q, Covariance& out) {
    Covariance W;
    const Scalar sum =
        columnBlocks<Pr>(F.data(), P.data(), Q.data(), W.data(), out.data(), std::make_integer_sequence<int, kB>{});
    mirror(out, std::make_integer_sequence<int, kB * kB>{});
    return sum;
  }

  static Covariance sandwichBlocks(const Covariance& A, const Covariance& P) {
    BlockKinds kinds{};
    for (int I = 0; I < N / 3; ++I)
      for (int J = 0; J < N / 3; ++J) {
        bool zero = true, identity = true;
        for (int c = 0; c < 3; ++c)
          for (int r = 0; r < 3; ++r) {
            const Scalar v = A(3 * I + r, 3 * J + c);
            zero = zero && v == Scalar(0);
            identity = identity && v == (r == c ? Scalar(1) : Scalar(0));
          }
        kinds[I][J] = zero ? BlockKind::Zero : identity ? BlockKind::Identity : BlockKind::General;
      }
    return sandwichBlocks(A, P, kinds);
  }

  /// A P A^T with A's 3x3 block structure given (kinds[I][J]: Zero, Identity, Scaled = a
  /// multiple of the identity, read from A, or General). Blocks declared zero are not read.
  template <typename Kinds>
  static Covariance sandwichBlocks(const Covariance& A, const Covariance& P, const Kinds& kinds) {
    constexpr int B = N / 3;
    int nnz[B], col[B][B];
    BlockKind kind[B][B];
    for (int I = 0; I < B; ++I) {
      nnz[I] = 0;
      for (int J = 0; J < B; ++J)
        if (kinds[I][J] != BlockKind::Zero) {
          kind[I][nnz[I]] = kinds[I][J];
          col[I][nnz[I]++] = J;
        }
    }
    const Scalar* a = A.data();
    const Scalar* p = P.data();
    Covariance AP;  // A P, block by block
    Scalar* ap = AP.data();
    for (int I = 0; I < B; ++I)
      for (int K = 0; K < B; ++K) {
        Scalar c[9] = {};
        for (int t = 0; t < nnz[I]; ++t) {
          const int J = col[I][t];
          const Scalar* pb = p + 3 * J + 3 * K * N;
          if (kind[I][t] == BlockKind::General)
            detail::mac3(a + 3 * I + 3 * J * N, N, pb, N, c);
          else if (kind[I][t] == BlockKind::Identity)
            detail::add3(pb, N, c);
          else
            detail::axpy3(a[3 * I + 3 * J * N], pb, N, c);
        }
        Scalar* d = ap + 3 * I + 3 * K * N;
        d[0] = c[0], d[1] = c[1], d[2] = c[2];
        d[N] = c[3], d[N + 1] = c[4], d[N + 2] = c[5];
        d[2 * N] = c[6], d[2 * N + 1] = c[7], d[2 * N + 2] = c[8];
      }
    Covariance out;  // (A P) A^T, upper block triangle, mirrored
    Scalar* o = out.data();
    for (int I = 0; I < B; ++I)
      for (int K = I; K < B; ++K) {
        Scalar c[9] = {};
        for (int t = 0; t < nnz[K]; ++t) {
          const int J = col[K][t];
          const Scalar* apb = ap + 3 * I + 3 * J * N;
          if (kind[K][t] == BlockKind::General)
            detail::mac3t(apb, N, a + 3 * K + 3 * J * N, N, c);
          else if (kind[K][t] == BlockKind::Identity)
            detail::add3(apb, N, c);
          else
            detail::axpy3(a[3 * K + 3 * J * N], apb, N, c);
        }
        for (int k = 0; k < 3; ++k)
          for (int r = 0; r < 3; ++r) {
            // exact symmetry: the diagonal block keeps its upper triangle
            const Scalar v = (K == I && r > k) ? c[3 * r + k] : c[3 * k + r];
            o[3 * I + r + (3 * K + k) * N] = v;
            o[3 * K + k + (3 * I + r) * N] = v;
          }
      }
    return out;
  }

  static Covariance sandwichElements(const Covariance& A, const Covariance& P) {
    int nnz[N];
    int col[N][N];
    for (int i = 0; i < N; ++i) {
      nnz[i] = 0;
      for (int k = 0; k < N; ++k)
        if (A(i, k) != Scalar(0)) col[i][nnz[i]++] = k;
    }
    Covariance AP;
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) {
        Scalar acc = Scalar(0);
        for (int t = 0; t < nnz[i]; ++t) acc += A(i, col[i][t]) * P(col[i][t], j);
        AP(i, j) = acc;
      }
    Covariance out;
    for (int i = 0; i < N; ++i)
      for (int j = i; j < N; ++j) {
        Scalar acc = Scalar(0);
        for (int t = 0; t < nnz[j]; ++t) acc += AP(i, col[j][t]) * A(j, col[j][t]);
        out(i, j) = acc;
        out(j, i) = acc;
      }
    return out;
  }

  /// A <- (A + A^T) / 2, in place, element by element.
  template <int M> static void symmetrise(Eigen::Matrix<Scalar, M, M>& A) {
    for (int i = 0; i < M; ++i)
      for (int j = i + 1; j < M; ++j) A(i, j) = A(j, i) = Scalar(0.5) * (A(i, j) + A(j, i));
  }
};

}  // namespace detail
}  // namespace mars
