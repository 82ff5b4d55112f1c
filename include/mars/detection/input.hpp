#pragma once
/// @file
/// What a point detector consumes: every point detector declares it as
/// `static constexpr DetectorInput kInput`, and Mars feeds it that statistic of the IMU residual.

namespace mars {

enum class DetectorInput : unsigned char {
  /// sqrt(chi^2 / dof), about 1 or less without attack (the paper's r_k): update(Scalar).
  Score,
  /// The residual's chi^2 with its degrees of freedom (6, or 8 with the tilt channel):
  /// update(Scalar chiSquare, int dof).
  ChiSquare,
  /// A signed scalar with zero mean without attack (one axis, an innovation): update(Scalar).
  /// The IMU residual has none, so Mars does not accept such a detector.
  Signed,
};

}  // namespace mars
