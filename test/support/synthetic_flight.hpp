#pragma once
// A small internal flight generator for the estimation tests: x500 truth integrated with RK4 at
// 1 kHz on the FULL rotor model, a geometric position/attitude controller on ground truth at
// 250 Hz, and sensors with x500-like noise (tachometers 250 Hz, GPS and compass 20 Hz, IMU
// 250 Hz). Deterministic from a seed. (The simulation component supersedes it.)
#include <cstdint>
#include <random>

#include <mars/mars.hpp>

namespace mars::test {

struct FlightNoise {
  double tach = 2.0;        // rad/s
  double gpsPos = 0.05;     // m
  double gpsVel = 0.05;     // m/s
  double compass = 0.02;    // rad
  double gyro = 0.003;      // rad/s per sample
  double accel = 0.03;      // m/s^2 per sample
};

class SyntheticFlight {
 public:
  using S = double;
  static constexpr int kBaseHz = 1000, kControlDiv = 4, kGpsDiv = 50;

  explicit SyntheticFlight(unsigned seed, FlightNoise noise = {}) : rng_(seed), noise_(noise) {
    af_ = x500<S>();
    par_ = RigidBodyParams<S>::fromAirframe(af_);
    x_.p = Vector3<S>(0, 0, -10);
    x_.q = quatFromEuler(0.0, 0.0, 0.3);
    omegaCmd_ = RotorSpeeds<S, 4>::Constant(af_.hoverSpeed());
    buildMixer();
    control();
  }

  /// Position set-point wander amplitude (m) and period (s) around the start point.
  void setWander(double amp, double period) { wanderAmp_ = amp; wanderPeriod_ = period; }

  /// Advances one control tick (4 ms); returns true when a GPS/compass sample is due at the new time.
  /// The rotor-speed command is formed at the start of each tick and held over it; after tick()
  /// the command for the next interval is already set, so tachometers() reads the speeds in
  /// effect at timeUs() (as a real tachometer does).
  bool tick() {
    bool gps = false;
    for (int i = 0; i < kControlDiv; ++i) {
      x_ = rk4Step(par_, x_, 1.0 / kBaseHz, [this](const RigidBodyState<S>& s) {
        return netWrenchFull(af_, omegaCmd_, Vector3<S>(s.q.conjugate() * s.v), s.Omega);
      });
      ++base_;
      if (base_ % kGpsDiv == 0) gps = true;
    }
    control();
    return gps;
  }

  std::int64_t timeUs() const { return base_ * 1000; }
  const RigidBodyState<S>& truth() const { return x_; }
  const Quadrotor<S>& airframe() const { return af_; }

  RotorSpeeds<S, 4> tachometers() {
    RotorSpeeds<S, 4> w = omegaCmd_;
    for (int i = 0; i < 4; ++i) w(i) += noise_.tach * n_(rng_);
    return w;
  }
  Vector3<S> gpsPosition() { return x_.p + noise_.gpsPos * gauss3(); }
  Vector3<S> gpsVelocity() { return x_.v + noise_.gpsVel * gauss3(); }
  S compass() { return wrapPi(yawOf(x_.q) + noise_.compass * n_(rng_)); }
  ImuSample<S> imu() {
    const auto d = derivative(par_, x_, netWrenchFull(af_, omegaCmd_, Vector3<S>(x_.q.conjugate() * x_.v), x_.Omega));
    ImuSample<S> s;
    s.accel = x_.q.conjugate() * (d.vDot - Vector3<S>(0, 0, kGravity<S>)) + noise_.accel * gauss3();
    s.gyro = x_.Omega + noise_.gyro * gauss3();
    return s;
  }

 private:
  Vector3<S> gauss3() { return Vector3<S>(n_(rng_), n_(rng_), n_(rng_)); }

  void buildMixer() {
    // Rows: thrust (up), tau_x, tau_y, tau_z per omega^2 at v = 0, Omega = 0.
    Eigen::Matrix<S, 4, 4> A;
    for (int i = 0; i < 4; ++i) {
      const Wrench<S> w = rotorNearHover(af_.rotor, af_.rotors[i], 1.0, Vector3<S>::Zero());
      const Vector3<S> tau = af_.rotors[i].position.cross(w.force) + w.torque;
      A.col(i) << -w.force.z(), tau;
    }
    mixer_ = A.inverse();
  }

  void control() {
    const double t = base_ * 1e-3;
    const double ph = 2.0 * EIGEN_PI * t / wanderPeriod_;
    const Vector3<S> pRef(wanderAmp_ * std::sin(ph), wanderAmp_ * std::sin(0.7 * ph), -10 + 0.3 * wanderAmp_ * std::sin(1.3 * ph));
    const Vector3<S> aDes = 2.0 * (pRef - x_.p) + 2.5 * (-x_.v);
    const Vector3<S> F = af_.mass * (aDes - Vector3<S>(0, 0, kGravity<S>));  // desired force, earth
    const Vector3<S> zB = -F.normalized();                                   // body z (down) wanted
    const double yaw = 0.3;
    const Vector3<S> xC(std::cos(yaw), std::sin(yaw), 0);
    const Vector3<S> yB = zB.cross(xC).normalized();
    Matrix3<S> Rd;
    Rd << yB.cross(zB), yB, zB;
    const Quaternion<S> qd(Rd);
    Quaternion<S> qe = x_.q.conjugate() * qd;
    const Vector3<S> eR = quatLog(qe);
    const Matrix3<S>& I = af_.inertia;
    const Vector3<S> tau = I * (60.0 * eR - 12.0 * x_.Omega) + x_.Omega.cross(I * x_.Omega);
    const double T = F.dot(-(x_.q * Vector3<S>::UnitZ()));
    Eigen::Matrix<S, 4, 1> cmd;
    cmd << T, tau;
    const Eigen::Matrix<S, 4, 1> w2 = mixer_ * cmd;
    for (int i = 0; i < 4; ++i) omegaCmd_(i) = std::sqrt(std::clamp(w2(i), 0.0, 1000.0 * 1000.0));
  }

  std::mt19937_64 rng_;
  std::normal_distribution<double> n_{0.0, 1.0};
  FlightNoise noise_;
  Quadrotor<S> af_;
  RigidBodyParams<S> par_;
  RigidBodyState<S> x_;
  RotorSpeeds<S, 4> omegaCmd_;
  Eigen::Matrix<S, 4, 4> mixer_;
  std::int64_t base_ = 0;
  double wanderAmp_ = 0.5, wanderPeriod_ = 8.0;
};

}  // namespace mars::test
