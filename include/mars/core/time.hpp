#pragma once
/// @file
/// Time stamps: signed microseconds since an arbitrary epoch (autopilot boot time). Every
/// stamp a component accepts lies in [0, kMaxTimeUs], so the difference of any two accepted
/// stamps, and an accepted stamp plus any configured delay, cannot overflow.

#include <cstdint>

namespace mars {

/// Largest accepted time stamp, us (2^62: about 146,000 years).
inline constexpr std::int64_t kMaxTimeUs = std::int64_t(1) << 62;

/// Whether tUs may be accepted as a time stamp.
constexpr bool validTimeUs(std::int64_t tUs) { return tUs >= 0 && tUs <= kMaxTimeUs; }

/// Seconds as microseconds, saturated to [0, kMaxTimeUs] (configured delays and periods).
template <typename Scalar> constexpr std::int64_t durationUs(Scalar seconds) {
  if (!(seconds > Scalar(0))) return 0;
  if (!(double(seconds) * 1e6 < double(kMaxTimeUs))) return kMaxTimeUs;
  return std::int64_t(double(seconds) * 1e6);
}

}  // namespace mars
