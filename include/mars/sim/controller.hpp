#pragma once
/// @file
/// PX4-style cascaded controller: position P and velocity PID (50 Hz) to a thrust vector and
/// attitude set-point; quaternion attitude P (250 Hz); body-rate PID with gyro low-pass (250 Hz,
/// 200 Hz in resilient mode); mixer. It reads whatever Estimate it is handed, so one loop serves
/// every estimator. Gains follow PX4's defaults (MPC_*, MC_*), rate gains in angular-acceleration
/// units (torque = I * output).

#include <algorithm>
#include <cmath>

#include "mars/core/math.hpp"
#include "mars/estimation/state.hpp"
#include "mars/model/airframe.hpp"
#include "mars/sim/mixer.hpp"

namespace mars::sim {

struct ControllerGains {
  Vector3<double> posP{0.95, 0.95, 1.0};                 ///< MPC_XY_P, MPC_Z_P (1/s)
  Vector3<double> velP{1.8, 1.8, 4.0};                   ///< MPC_*_VEL_P_ACC (1/s)
  Vector3<double> velI{0.4, 0.4, 2.0};                   ///< MPC_*_VEL_I_ACC (1/s^2)
  Vector3<double> velD{0.2, 0.2, 0.0};                   ///< MPC_*_VEL_D_ACC (-)
  double maxVelXY{5.0}, maxVelUp{3.0}, maxVelDown{1.5};  ///< m/s
  double maxAccXY{5.0};                                  ///< m/s^2
  double maxTilt{0.7854};                                ///< rad (MPC_TILTMAX_AIR 45 deg)
  Vector3<double> attP{6.5, 6.5, 2.8};                   ///< MC_ROLL_P, MC_PITCH_P, MC_YAW_P
  Vector3<double> maxRate{3.84, 3.84, 3.49};             ///< rad/s (220, 220, 200 deg/s)
  Vector3<double> rateP{20.0, 20.0, 10.0};               ///< 1/s
  Vector3<double> rateI{10.0, 10.0, 5.0};                ///< 1/s^2
  Vector3<double> rateD{0.15, 0.15, 0.0};                ///< -
  double rateIntegralLimit{3.0};                         ///< rad/s^2 of integral authority
  double gyroCutoffHz{30.0};                             ///< IMU_GYRO_CUTOFF
};

/// Position set-point with velocity feed-forward and yaw.
struct Setpoint {
  Vector3<double> p{Vector3<double>::Zero()};
  Vector3<double> vFF{Vector3<double>::Zero()};
  double yaw{0};
};

/// First-order low-pass (bilinear-free exponential form), per axis.
struct LowPass3 {
  Vector3<double> y{Vector3<double>::Zero()};
  bool init{false};
  Vector3<double> step(const Vector3<double>& x, double cutoffHz, double dt) {
    if (!init) {
      y = x;
      init = true;
      return y;
    }
    const double a = 1.0 - std::exp(-2.0 * kPi * cutoffHz * dt);
    y += a * (x - y);
    return y;
  }
};

template <int N> class CascadeController {
 public:
  CascadeController(const Airframe<double, N>& af, const ControllerGains& g = {}) : af_(af), g_(g), mixer_(af) {
    qSp_ = Quaternion<double>::Identity();
    thrustSp_ = af.mass * kGravity<double>;
  }

  /// Outer loop (50 Hz): position P + velocity PID -> thrust vector -> attitude set-point.
  void positionStep(const Estimate<double>& e, const Setpoint& sp, double dt) {
    Vector3<double> vSp = g_.posP.cwiseProduct(sp.p - e.p) + sp.vFF;
    const double vxy = vSp.head<2>().norm();
    if (vxy > g_.maxVelXY) vSp.head<2>() *= g_.maxVelXY / vxy;
    vSp.z() = std::clamp(vSp.z(), -g_.maxVelUp, g_.maxVelDown);
    const Vector3<double> ev = vSp - e.v;
    const Vector3<double> dv = hasPrevV_ ? Vector3<double>((e.v - prevV_) / dt) : Vector3<double>::Zero();
    prevV_ = e.v;
    hasPrevV_ = true;
    Vector3<double> acc = g_.velP.cwiseProduct(ev) + velInt_ - g_.velD.cwiseProduct(dv);
    const double axy = acc.head<2>().norm();
    if (axy > g_.maxAccXY) acc.head<2>() *= g_.maxAccXY / axy;
    // integrate with anti-windup (clamped to the acceleration authority)
    velInt_ += g_.velI.cwiseProduct(ev) * dt;
    velInt_ = velInt_.cwiseMax(-Vector3<double>::Constant(3.0)).cwiseMin(Vector3<double>::Constant(3.0));
    Vector3<double> F = af_.mass * (acc - Vector3<double>(0, 0, kGravity<double>));  // desired force, earth
    if (F.z() > -0.1 * af_.mass * kGravity<double>) F.z() = -0.1 * af_.mass * kGravity<double>;
    // tilt limit: the angle between -F and earth up
    const double horiz = F.head<2>().norm(), up = -F.z();
    const double maxH = up * std::tan(g_.maxTilt);
    if (horiz > maxH) F.head<2>() *= maxH / horiz;
    thrustSp_ = std::min(F.norm(), 0.95 * mixer_.maxThrust());
    const Vector3<double> zB = -F.normalized();
    const Vector3<double> xC(std::cos(sp.yaw), std::sin(sp.yaw), 0.0);
    Vector3<double> yB = zB.cross(xC);
    yB = yB.norm() > 1e-6 ? Vector3<double>(yB.normalized()) : Vector3<double>::UnitY();
    Matrix3<double> R;
    R << yB.cross(zB), yB, zB;
    qSp_ = Quaternion<double>(R);
  }

  /// Inner loops (attitude P and rate PID) at the rate-loop period dt; returns rotor commands.
  RotorSpeeds<double, N> attitudeRateStep(const Estimate<double>& e, double dt) {
    Quaternion<double> qe = e.q.conjugate() * qSp_;
    if (qe.w() < 0) qe.coeffs() = -qe.coeffs();
    Vector3<double> rateSp = g_.attP.cwiseProduct(2.0 * qe.vec());
    rateSp = rateSp.cwiseMax(-g_.maxRate).cwiseMin(g_.maxRate);
    const Vector3<double> rate = gyroLp_.step(e.Omega, g_.gyroCutoffHz, dt);
    const Vector3<double> er = rateSp - rate;
    const Vector3<double> dRate = hasPrevRate_ ? Vector3<double>((rate - prevRate_) / dt) : Vector3<double>::Zero();
    prevRate_ = rate;
    hasPrevRate_ = true;
    rateInt_ += g_.rateI.cwiseProduct(er) * dt;
    rateInt_ = rateInt_.cwiseMax(-Vector3<double>::Constant(g_.rateIntegralLimit))
                   .cwiseMin(Vector3<double>::Constant(g_.rateIntegralLimit));
    const Vector3<double> angAcc = g_.rateP.cwiseProduct(er) + rateInt_ - g_.rateD.cwiseProduct(dRate);
    const Vector3<double> tau = af_.inertia * angAcc + rate.cross(af_.inertia * rate);
    // collective along the current body z: project the thrust set-point (never below 50%)
    const double cosTilt = std::max(0.5, (e.q * Vector3<double>::UnitZ()).dot(qSp_ * Vector3<double>::UnitZ()));
    lastTau_ = tau;
    return mixer_.mix(thrustSp_ * cosTilt, tau);
  }

  /// Clears integrators and filters (e.g. when the estimate source changes abruptly).
  void resetInnerState() {
    rateInt_.setZero();
    hasPrevRate_ = false;
    gyroLp_.init = false;
  }

  const Quaternion<double>& attitudeSetpoint() const { return qSp_; }
  double thrustSetpoint() const { return thrustSp_; }
  const Vector3<double>& lastTorque() const { return lastTau_; }
  ControllerGains& gains() { return g_; }

 private:
  Airframe<double, N> af_;
  ControllerGains g_;
  Mixer<double, N> mixer_;
  Quaternion<double> qSp_;
  double thrustSp_;
  Vector3<double> velInt_{Vector3<double>::Zero()}, prevV_{Vector3<double>::Zero()};
  bool hasPrevV_{false};
  Vector3<double> rateInt_{Vector3<double>::Zero()}, prevRate_{Vector3<double>::Zero()};
  bool hasPrevRate_{false};
  LowPass3 gyroLp_{};
  Vector3<double> lastTau_{Vector3<double>::Zero()};
};

}  // namespace mars::sim
