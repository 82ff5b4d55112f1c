#pragma once
/// @file
/// mars-replay's core: the MARS pipeline (Mars<double, N>) fed from a FlightLog in time
/// order, scored against the log's own attitude (the on-board estimate, or motion capture when
/// the mapping names it), and its report. Used by the mars-replay command and by the tests.
///
/// Feeding: every gyro sample is an IMU sample (the accelerometer interpolated onto it), followed
/// by one control tick (Mars::step); the tachometers are fed as logged, before the IMU sample
/// they precede; position, velocity and the heading (the yaw of the log's attitude) at
/// ReplayOptions::aidingHz. The replay runs from the first to the last sample with the mean rotor
/// speed above 30% of its 95th percentile (0.3 s after take-off), or to touchdown
/// (ReplayOptions::landingHeightM): the rotor model has no ground contact. The resilient estimator
/// starts from the log's state at the first in-air sample.

#include <string>
#include <vector>

#include <mars/io/coefficients.hpp>

#include "flight_log.hpp"

namespace mars::identify {

struct ReplayOptions {
  double aidingHz{50};          ///< position/velocity and heading fixes per second
  std::string attack{"none"};   ///< none, ar-dos, side-swing, switching, emi (mars::sim attacks)
  double injectAfterS{4};       ///< attack start after the replay's start, s
  double injectForS{2};         ///< attack duration, s
  double nearHoverTiltDeg{20};  ///< near hover: reference tilt below this
  double alarmTiltDeg{30};      ///< "no alarm while the tilt is under" this (attack-free check)
  double divergedTiltDeg{30};   ///< a tilt error above this must be flagged Diverged ...
  double flagWithinS{0.5};      ///< ... within this long
  /// A log that starts on the ground ends its replay at touchdown: the first return within this
  /// height (m) of the take-off height after climbing minClimbM above it. 0: to the last in-air sample.
  double landingHeightM{0.15};
  double minClimbM{0.5};
  /// Raise the RSE's process noise (io::applyModelError) and the accelerometer residual's floor
  /// (io::applyResidualFloor) to the model error the coefficient file records; false: the
  /// library defaults.
  bool modelError{true};
  /// Still air (indoor flight): the RSE's wind is pinned at zero (RseDisturbanceNoise::stillAir).
  bool stillAir{false};
};

/// What one replay measured (angles in degrees, times in seconds from the replay's start).
struct ReplayResult {
  std::string log;
  bool modelError{false};     ///< the file's model error was applied
  bool residualFloor{false};  ///< the file's IMU noise and specific-force RMS raised the residual's floors
  double startS{0}, endS{0};  ///< log time of the replayed segment
  double touchdownS{-1};      ///< log time of the touchdown that ended it (-1: none found, or not looked for)
  std::size_t ticks{0};
  double tiltErrRmsNearHover{0};        ///< RSE tilt error, RMS over near-hover ticks
  double tiltErrP95{0}, tiltErrMax{0};  ///< over the whole replay
  double rateErrRms{0};                 ///< |Omega_RSE - gyro|, rad/s
  double nearHoverFraction{0};
  /// The tilt error over the RSE's own tilt sigma, RMS near hover and elsewhere (1: an honest
  /// attitude covariance), and the share of ticks beyond 3 sigma.
  double tiltErrOverSigmaNearHover{0}, tiltErrOverSigmaElsewhere{0}, beyond3SigmaFraction{0};
  double firstTiltErr10S{-1}, firstTiltErr30S{-1};  ///< first time above 10 / 30 deg (-1: never)
  int alarmsUnderTilt{0};                           ///< system alarms raised while the reference tilt < alarmTiltDeg
  int alarmsTotal{0};
  double alarmSecondsUnderTilt{0};  ///< time the alarm was raised (whenever raised) while the tilt < alarmTiltDeg
  double firstAlarmS{-1};
  double attackStartS{-1};        ///< with --inject
  double alarmLatencyS{-1};       ///< first alarm at or after the attack start, minus it (-1: none)
  bool alarmBeforeAttack{false};  ///< the alarm was already raised when the attack started: no latency
  int divergenceEpisodes{0};      ///< times the tilt error crossed divergedTiltDeg
  int divergenceFlagged{0};       ///< of those, health Diverged within flagWithinS
  /// episodes above divergedTiltDeg for longer than flagWithinS without Diverged within flagWithinS
  int divergenceMissed{0};
  double worstFlagDelayS{0};          ///< longest time above divergedTiltDeg before Diverged
  double modeSeconds[4]{0, 0, 0, 0};  ///< time in nominal, braking, near-hover restore, recovered flight
  double detectingS{0};               ///< time the residual detector ran (MarsHealth::detecting)
  int reacquisitions{0};              ///< fixes that re-acquired the resilient attitude (Reanchored)
  int nonlinearFixes{0};              ///< fixes refused as beyond the linearisation (Nonlinear)
  int fixJumps{
      0};  ///< jumps of the logged position the RSE reset its position and velocity to (AidingParams::fixJumpM)
  std::string csv;  ///< per tick
};

/// Runs MARS over the log's in-air part. Errors: no position stream, no flight, a
/// coefficient file for another vehicle.
Error replayFlight(const FlightLog& log, const VehicleModel& vehicle, const io::CoefficientSet& c,
                   const ReplayOptions& opt, ReplayResult& out);

/// Markdown report over several replays.
std::string replayReport(const std::vector<ReplayResult>& r, const ReplayOptions& opt,
                         const std::string& coefficientFile);

}  // namespace mars::identify
