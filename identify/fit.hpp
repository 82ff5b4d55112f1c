#pragma once
/// @file
/// Nonlinear least-squares fit of the rotor model (paper eq. 1 or 2 through eq. 3) and the
/// torque compensation (eq. 4) in Ceres, with automatic differentiation, a Huber loss and bounds.
///
/// Stage 1 fits, on the training part of the in-air samples,
///   m (f_meas - L(r) - b_acc) = sum_i F_i(a, lambda)           (force, body FRD)
///   I Omega_dot + Omega x I Omega = sum_i CA_i x F_i + M_i(b, mu)  (torque)
/// (CA_i measured from a fitted x/y centre-of-mass offset: bilinear, hence nonlinear least squares)
/// with L(r) = Omega_dot x r + Omega x (Omega x r) the lever arm of an IMU at r from the centre
/// of mass, I = diag(s_x, s_y, 1) I_0 when inertia scales are fitted and b_acc a constant
/// x/y accelerometer bias with a Gaussian prior. A z bias is not fitted (it trades against a);
/// its prior width is added to a's standard error. The full model (default) is used whenever body rates are logged (they
/// always are: the torque needs them): eq. 2 neglects the hub velocities Omega x CA_i, whose
/// rotor drag damps yaw and biases b by a few percent on an x500. Stage 2 fits the torque the
/// near-hover model leaves unexplained, evaluated the way the resilient estimator uses it
/// (heading-frame velocity v_H), as K_cp v_H + tau_b. Residuals are weighted by robust per-axis
/// scales; standard errors come from ceres::Covariance, inflated by the residuals' integrated
/// autocorrelation time (the samples are not independent). One second in every 1/holdOut is held out.

#include <string>
#include <vector>

#include <mars/io/coefficients.hpp>

#include "preprocess.hpp"

namespace mars::identify {

struct FitOptions {
  bool fullModel{true};         ///< eq. 1 (hub velocities V_C + Omega x CA_i, lambda2/4, mu2/4); false: eq. 2
  bool accelBias{true};         ///< fit a constant x/y accelerometer bias (nuisance) under a Gaussian prior
  double accelBiasSigma{0.02};  ///< prior standard deviation of the bias, m/s^2; for z (not fitted) it enters a's error
  bool fitInertia{false};       ///< fit roll and pitch inertia scale factors s_x, s_y
  bool fitCenterOfMass{true};   ///< estimate the centre of mass's x/y offset from the geometry's origin (m)
  bool comFromHoverBalance{
      false};                 ///< that offset from the quasi-static rotor balance, held in the fit (default: fitted)
  bool flappingMoment{true};  ///< fit mu5: a spin-independent moment -omega mu5 (v_A x k_i) (blade flapping)
  bool fitArmRatio{true};     ///< fit a scale of the rotors' x positions (stretched frames)
  bool rotorInertia{true};    ///< fit the rotor-inertia reaction torque -eps_i J_r domega_i/dt k_i (yaw)
  bool diagonalKcp{true};     ///< the paper's per-axis K_cp (default); false: a full 3x3
  /// fit the IMU's position from the centre of mass (m, body FRD): the accelerometer senses
  /// Omega_dot x r + Omega x (Omega x r) besides the centre's specific force
  bool imuPosition{true};
  double holdOut{0.2};          ///< fraction kept for validation: every (1/holdOut)-th one-second block
  double huberDelta{3.0};       ///< Huber threshold, in units of the robust residual scale
  double scalePriorSigma{0.5};  ///< uncertainty of the nominal vehicle's scales (inertia, arm ratio): a weak
                                ///< scale is held at its inverse-variance mean with 1 (0: at 1)
  bool allowWeak{false};        ///< keep a poorly determined coefficient at its fitted value instead of holding it
  double maxThrustRmsFraction{0.15};  ///< usable: held-out thrust RMS error at most this fraction of the mean thrust
};

/// One fitted (or held) parameter.
struct FitParameter {
  std::string name, unit;
  double value{0}, stdError{0};
  bool fitted{true};  ///< false: held at its null value (too little excitation), standard error 0
};

/// Quality of one channel on the training samples and on the held-out samples.
struct ChannelFit {
  std::string name, unit;
  double rmsTrain{0}, r2Train{0}, rmsTest{0}, r2Test{0}, stdTest{0};
};

/// One sample of the fitted-against-measured series (for the plot).
struct FitSeriesRow {
  double t{0};
  bool test{false};
  double thrustMeas{0}, thrustFit{0};
  Vector3<double> torqueMeas{Vector3<double>::Zero()}, torqueFit{Vector3<double>::Zero()},
      torqueComp{Vector3<double>::Zero()};
};

struct FitResult {
  io::CoefficientSet coefficients;
  std::vector<FitParameter> parameters;  ///< rotor, inertia scales, compensation
  std::vector<ChannelFit> channels;      ///< fx, fy, fz, tau_x, tau_y, tau_z (rotor model), tau_* compensated
  std::vector<FitSeriesRow> series;
  double armScaleX{1};     ///< fitted scale of the rotors' x positions (1: the nominal geometry)
  double mu5{0};           ///< spin-independent flapping moment coefficient; 0 when not fitted
  double rotorInertia{0};  ///< J_r (kg m^2, per kg for a per-unit-mass vehicle); 0 when not fitted
  Vector3<double> accelBias{Vector3<double>::Zero()};  ///< the first flight's x/y accelerometer bias
  std::size_t trainSamples{0}, testSamples{0};
  double inflation{1};       ///< covariance inflation (integrated autocorrelation time)
  std::string solverReport;  ///< Ceres' brief reports of both stages
  std::vector<std::string> warnings;
  std::vector<std::string> notes;  ///< how held quantities were set (reported, not warnings)
  const FitParameter* find(const std::string& name) const {
    for (const auto& p : parameters)
      if (p.name == name) return &p;
    return nullptr;
  }
};

/// Runs both stages. A poorly determined lambda1 or inertia scale is held at its null value (0, 1)
/// and the fit repeated; a poorly determined b is kept with a warning. Errors: too few samples,
/// rank-deficient information, a poorly determined a, a held-out thrust RMS error above
/// maxThrustRmsFraction of the mean thrust. Samples of several flights (Samples::flight) share
/// the rotor coefficients; each flight has its own accelerometer bias.
Error fitCoefficients(const Samples& s, const VehicleModel& vehicle, const FitOptions& opt, FitResult& out);

/// Scores a fitted set on samples it was not fitted on (another flight): channels as in
/// FitResult::channels, every sample counted as held out. The x/y accelerometer bias of those
/// flights is a nuisance: the mean force residual per flight is removed from force_x/force_y.
std::vector<ChannelFit> scoreFit(const FitResult& fit, const Samples& s, const VehicleModel& vehicle,
                                 const FitOptions& opt);

}  // namespace mars::identify
