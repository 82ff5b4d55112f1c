#pragma once
/// @file
/// From a log's streams to fit samples: one uniform time grid (linear interpolation,
/// normalised quaternion interpolation), zero-phase Savitzky-Golay smoothing and
/// differentiation (the same window for every signal, so no signal lags another), in-air
/// segment selection, decimation to about one sample per smoothing window.

#include <limits>
#include <string>
#include <vector>

#include "flight_log.hpp"

namespace mars::identify {

struct PrepareOptions {
  double rateHz{0};      ///< grid rate; 0: the rotor-speed stream's median rate (50..1000 Hz)
  double windowS{0.04};  ///< Savitzky-Golay window (quadratic), s
  double t0{-std::numeric_limits<double>::infinity()};  ///< keep samples at or after t0 (log time, s)
  double t1{std::numeric_limits<double>::infinity()};   ///< keep samples at or before t1
  double inAirFraction{0.3};  ///< in air: mean rotor speed above this fraction of its 95th percentile
  double trimS{0.5};          ///< drop this long at both ends of every in-air segment
  double minAirS{3.0};        ///< fewer in-air seconds than this is an error
  std::size_t maxGridBytes{kDefaultMemoryBudget};  ///< memory for the resampling grid; more is an error
  double rotorDelayS{0};  ///< the rotor-speed stream lags the motion streams by this much (s): its
                          ///< time stamps are moved back by it (telemetry and filter delays)
};

/// Fit samples (decimated): everything body FRD except vEarth.
struct Samples {
  int rotors{0};
  double gridHz{0};
  int decimation{1};
  std::vector<double> t;
  std::vector<double> omega;                             ///< t.size() x rotors, rad/s
  std::vector<double> omegaDot;                          ///< t.size() x rotors, rad/s^2 (same smoothing)
  std::vector<int> flight;                               ///< which log each sample comes from (0 for one log)
  std::vector<Vector3<double>> gyro, gyroDot;            ///< rad/s, rad/s^2
  std::vector<Vector3<double>> specificForce;            ///< m/s^2
  std::vector<Vector3<double>> vBody, vHeading, vEarth;  ///< m/s
  std::vector<Quaternion<double>> q;
  double airSeconds{0};
  /// The IMU's high-frequency noise in the air: RMS of the raw samples (on the grid) about their
  /// smoothed value, per body axis; the largest over the logs (0: no accelerometer stream).
  Vector3<double> gyroNoise{Vector3<double>::Zero()}, accelNoise{Vector3<double>::Zero()};
  int flights{1};  ///< number of logs (1 + the largest flight index)
  std::size_t size() const { return t.size(); }
};

/// Appends `more` (one or several logs) to `into` as further flights (indices continue); both must have
/// the same rotor count.
Error appendSamples(Samples& into, const Samples& more);

/// The samples of one flight, or of every flight but one (`except`): for leave-one-flight-out.
Samples selectFlights(const Samples& s, int flight, bool except);

/// Bytes the grid needs per sample for a vehicle with this many rotors (every resampled and
/// filtered signal, and the in-air selection's working arrays).
std::size_t gridBytesPerSample(int rotors);

/// Aligns, smooths, selects and decimates. Errors name the problem (too short, no flight, a grid
/// beyond the memory limit, …).
Error prepareSamples(const FlightLog& log, const PrepareOptions& opt, Samples& out);

/// Savitzky-Golay weights (quadratic fit over 2h+1 points): row 0 smooths, row 1 differentiates
/// (per sample; divide by dt).
void savitzkyGolay(int h, std::vector<double>& smooth, std::vector<double>& derivative);

}  // namespace mars::identify
