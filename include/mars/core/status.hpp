#pragma once
/// @file
/// Status codes returned by every per-step function (no exceptions).

namespace mars {

/// Outcome of a per-step call. `Ok` and the five "accepted" codes below (see accepted()) mean the
/// call took effect, each saying once what it had to do; every other code leaves the callee's
/// state untouched.
enum class Status : unsigned char {
  Ok = 0,
  NonFinite,        ///< an input or measurement holds NaN or Inf
  BadTimeStep,      ///< dt <= 0, or a jump beyond the maximum step not (yet) confirmed by the next sample
  OutOfOrder,       ///< time stamp older than (or equal to) the last accepted one
  Stale,            ///< a required input is older than its allowed age
  NotInitialized,   ///< the filter or component has not been initialised
  Rejected,         ///< measurement rejected by the chi-square innovation gate
  Singular,         ///< a matrix that must be inverted is not positive definite
  InvalidArgument,  ///< a parameter is out of its documented domain
  BadTimestamp,     ///< time stamp outside [0, kMaxTimeUs], or too far ahead of the estimator's time
  Nonlinear,        ///< the update would turn the attitude beyond its linearisation (AidingParams::maxAttitudeStep)
  // accepted, with a note:
  Bridged,      ///< a gap in the stream was bridged by bounded sub-steps with the held input
  Reanchored,   ///< gap too long to bridge (clock re-anchored), or a fix that reset p and v to it
  Substituted,  ///< an implausible input value was replaced by its prediction
  Ungated,      ///< fused past the gate after the gate's timeout of continuous rejections
  Deferred,     ///< held until the estimator's delayed horizon reaches its stamp (AidingParams::fixDelayS)
  Debiased      ///< a compass that jumped, fused with the jump taken off (AidingParams::headingJumpHoldUs)
};

/// Whether a call with this outcome took effect (Ok, or Ok with a note).
constexpr bool accepted(Status s) {
  return s == Status::Ok || s == Status::Bridged || s == Status::Reanchored || s == Status::Substituted ||
         s == Status::Ungated || s == Status::Deferred || s == Status::Debiased;
}

/// Short, static, human-readable name of a status (for logs; no allocation).
constexpr const char* toString(Status s) {
  switch (s) {
    case Status::Ok:
      return "ok";
    case Status::NonFinite:
      return "non-finite input";
    case Status::BadTimeStep:
      return "bad time step";
    case Status::OutOfOrder:
      return "out-of-order time stamp";
    case Status::Stale:
      return "stale input";
    case Status::NotInitialized:
      return "not initialised";
    case Status::Rejected:
      return "rejected by gate";
    case Status::Singular:
      return "singular matrix";
    case Status::InvalidArgument:
      return "invalid argument";
    case Status::BadTimestamp:
      return "time stamp out of range or too far ahead";
    case Status::Nonlinear:
      return "rejected: attitude step beyond the linearisation";
    case Status::Bridged:
      return "ok: gap bridged";
    case Status::Reanchored:
      return "ok: clock re-anchored after a long gap";
    case Status::Substituted:
      return "ok: implausible input replaced";
    case Status::Ungated:
      return "ok: fused past the gate after its timeout";
    case Status::Deferred:
      return "ok: held for the delayed horizon";
    case Status::Debiased:
      return "ok: fused with the compass's jump taken off";
  }
  return "unknown";
}

}  // namespace mars
