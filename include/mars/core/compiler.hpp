#pragma once
/// @file Compiler attributes of the per-step code, empty where the compiler lacks them.
///   MARS_FLATTEN   inline every call inside the function (one straight-line body per hot path:
///                  no call overhead between the many small fixed-size Eigen operations)
///   MARS_NOINLINE  keep a small kernel out of line (one copy shared by every caller)
/// Define either before including mars to override it (e.g. empty).

#if defined(__GNUC__) || defined(__clang__)
#ifndef MARS_FLATTEN
#define MARS_FLATTEN __attribute__((flatten))
#endif
#ifndef MARS_NOINLINE
#define MARS_NOINLINE __attribute__((noinline))
#endif
#else
#ifndef MARS_FLATTEN
#define MARS_FLATTEN
#endif
#ifndef MARS_NOINLINE
#define MARS_NOINLINE
#endif
#endif
