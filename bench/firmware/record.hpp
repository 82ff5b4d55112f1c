#pragma once
// One recorded control tick of sensor input for the firmware (inputs.inc is an array of these,
// generated on the host by mars_record_inputs from a closed-loop mars::sim flight).
#include <cstdint>

namespace mars::firmware {

struct Record {
  std::int64_t tUs;
  float gyro[3], accel[3];
  float omega[4];          ///< tachometer rotor speeds, rad/s
  std::int64_t gpsTimeUs;  ///< 0: no fix this tick
  float gpsP[3], gpsV[3];
  std::uint8_t hasHeading;
  float heading;
};

}  // namespace mars::firmware
