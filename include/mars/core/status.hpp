#pragma once
/// @file Status codes returned by every per-step function (no exceptions).

namespace mars {

/// Outcome of a per-step call. Anything but `Ok` leaves the callee's state untouched.
enum class Status : unsigned char {
  Ok = 0,
  NonFinite,       ///< an input or measurement holds NaN or Inf
  BadTimeStep,     ///< dt <= 0 or dt above the configured maximum
  OutOfOrder,      ///< time stamp older than (or equal to) the last accepted one
  Stale,           ///< a required input is older than its allowed age
  NotInitialized,  ///< the filter or component has not been initialised
  Rejected,        ///< measurement rejected by the chi-square innovation gate
  Singular,        ///< a matrix that must be inverted is not positive definite
  InvalidArgument  ///< a parameter is out of its documented domain
};

/// Short, static, human-readable name of a status (for logs; no allocation).
constexpr const char* toString(Status s) {
  switch (s) {
    case Status::Ok: return "ok";
    case Status::NonFinite: return "non-finite input";
    case Status::BadTimeStep: return "bad time step";
    case Status::OutOfOrder: return "out-of-order time stamp";
    case Status::Stale: return "stale input";
    case Status::NotInitialized: return "not initialised";
    case Status::Rejected: return "rejected by gate";
    case Status::Singular: return "singular matrix";
    case Status::InvalidArgument: return "invalid argument";
  }
  return "unknown";
}

}  // namespace mars
