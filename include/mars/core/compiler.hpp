#pragma once
/// @file
/// Compiler attributes of the per-step code, empty where the compiler lacks them.
///   MARS_FLATTEN   inline every call inside the function (one straight-line body per hot path:
///                  no call overhead between the many small fixed-size Eigen operations)
///   MARS_NOINLINE  keep a small kernel out of line (one copy shared by every caller)
///   MARS_RESTRICT  a kernel's pointer arguments do not alias (its output is not its input)
///   MARS_COMPACT   1: the size-optimised build for flash-constrained flight controllers. Ekf's
///                  covariance propagation and updates run in rolled, run-time-dimension kernels
///                  (estimation/detail/compact_kernels.hpp), one copy per Scalar shared by every filter
///                  (flattened callers keep them out of line). Same results to rounding, more
///                  instructions per step. 0 (default): fixed-size, unrolled, fastest.
/// Define any of them before including mars to override it (e.g. MARS_FLATTEN empty). MARS_COMPACT
/// only chooses the default of the estimators' `Compact` template parameter (Ekf, AidedFilter,
/// ResilientEstimator, StandardEstimator, MarsConfig): name it explicitly and both kernels live
/// in one program (`Ekf<State, true>` beside `Ekf<State, false>`). Code of your own that uses
/// the defaults should still see one MARS_COMPACT per program.

#ifndef MARS_COMPACT
#define MARS_COMPACT 0
#endif

namespace mars {
/// The default of the estimators' Compact template parameter (MARS_COMPACT).
inline constexpr bool kCompactDefault = MARS_COMPACT != 0;
}  // namespace mars

#if defined(__GNUC__) || defined(__clang__)
#ifndef MARS_FLATTEN
#define MARS_FLATTEN __attribute__((flatten))
#endif
#ifndef MARS_NOINLINE
#define MARS_NOINLINE __attribute__((noinline))
#endif
#ifndef MARS_RESTRICT
#define MARS_RESTRICT __restrict__
#endif
#else
#ifndef MARS_FLATTEN
#define MARS_FLATTEN
#endif
#ifndef MARS_NOINLINE
#define MARS_NOINLINE
#endif
#ifndef MARS_RESTRICT
#define MARS_RESTRICT
#endif
#endif
