#pragma once
// The MARS step as the firmware runs it (float, quad-x x500): one translation unit so that its
// code size can be read off its object file.
#include <cstdint>

#include "record.hpp"

namespace mars::firmware {

/// What each tick produced, folded into the checksum.
struct TickOutput {
  float q[4], omega[3], p[3];
  float score;
  int mode;
  bool alarm;
};

/// Initialises MARS at rest-free hover at p0 (NED, m).
void marsInit(const float p0[3]);
/// Sensor callbacks and the control step of one tick (what the autopilot calls).
void marsOnImu(const Record& r);   ///< standard-estimator prediction, residual, detector
void marsOnTach(const Record& r);  ///< resilient-estimator prediction
void marsOnGps(const Record& r);
void marsOnHeading(const Record& r);
TickOutput marsStep(std::int64_t tUs);

}  // namespace mars::firmware
