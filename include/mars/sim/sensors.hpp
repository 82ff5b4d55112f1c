#pragma once
/// @file
/// Simulated sensors with realistic errors: IMU (white noise, bias random walk, full-scale
/// range), tachometers (noise, quantisation), GPS position/velocity (noise, latency), compass
/// or 3-axis magnetometer.
/// Rates are given as divisors of the plant's base rate so sampling is exact and deterministic.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "mars/core/math.hpp"
#include "mars/estimation/measurements.hpp"
#include "mars/model/wrench.hpp"
#include "mars/sim/random.hpp"

namespace mars::sim {

/// Sensor rates and error magnitudes.
struct SensorProfile {
  int baseHz{1000};  ///< plant integration rate
  int imuHz{250};
  int tachHz{250};
  int gpsHz{20};
  int compassHz{20};
  // IMU
  double gyroNoise{0.003};     ///< rad/s, per-sample standard deviation
  double accelNoise{0.03};     ///< m/s^2, per sample
  double gyroBiasWalk{2e-5};   ///< rad/s per sqrt(s)
  double accelBiasWalk{2e-4};  ///< m/s^2 per sqrt(s)
  double gyroRange{70.0};      ///< rad/s full scale (about 4000 deg/s)
  double accelRange{300.0};    ///< m/s^2 full scale (about 32 g)
  // tachometers
  double tachNoise{2.0};    ///< rad/s
  double tachQuantum{0.0};  ///< rad/s per count, 0 = none
  /// first-order lag of the reported speeds (s; ESC telemetry is filtered: the two shared real
  /// 5-inch flights lag their motion by 10-15 ms), 0 = none
  double tachLagS{0.0};
  // GPS / motion capture
  double gpsPosNoise{0.05};  ///< m
  double gpsVelNoise{0.05};  ///< m/s
  int gpsLatencyUs{0};       ///< delivery delay, multiple of the base period
  // compass
  double compassNoise{0.02};  ///< rad
  /// A 3-axis magnetometer in place of the compass: the compass stream (compassHz) delivers the
  /// body-frame field (FlightComputer::onMagnetometer) instead of a heading.
  bool magnetometer{false};
  double magNoise{0.02};            ///< of the normalised reading, per axis
  double magMisalignmentDeg{1.0};   ///< calibration residual: a fixed rotation, random axis per seed
  double magInclinationDeg{63.03};  ///< dip of the earth field (positive down)
  double magDeclinationDeg{0.0};    ///< east of true north

  /// The paper's PX4 SITL rates (Table 5): IMU and tachometers 250 Hz, GPS and compass 20 Hz.
  static SensorProfile sitl() { return SensorProfile{}; }
  /// The paper's X500 hardware (Table 7): IMU 800 Hz, tachometers 200 Hz, motion capture 10 Hz.
  static SensorProfile x500Hardware() {
    SensorProfile p;
    p.baseHz = 4000;
    p.imuHz = 800;
    p.tachHz = 200;
    p.gpsHz = 10;
    p.compassHz = 10;
    p.gpsPosNoise = 0.005;
    p.gpsVelNoise = 0.02;
    p.compassNoise = 0.01;
    p.tachQuantum = 2.0 * kPi / 60.0;  // 1 rpm counts
    return p;
  }
  int divisor(int hz) const { return baseHz / hz; }
  std::int64_t basePeriodUs() const { return 1000000 / baseHz; }
};

struct ImuReading {
  std::int64_t timeUs{0};
  std::int64_t index{0};  ///< sample counter (the attack formulas use it)
  Vector3<double> gyro{Vector3<double>::Zero()};
  Vector3<double> accel{Vector3<double>::Zero()};
};

/// IMU with white noise and bias random walk; saturation is applied after any attack (the ADC
/// limits whatever reaches it), see saturate().
class ImuSensor {
 public:
  ImuSensor(const SensorProfile& p, std::uint64_t seed) : p_(p), rng_(seed) {}
  ImuReading sample(std::int64_t tUs, const Vector3<double>& trueRate, const Vector3<double>& specificForce) {
    const double dt = 1.0 / p_.imuHz;
    for (int i = 0; i < 3; ++i) {
      bg_(i) += p_.gyroBiasWalk * std::sqrt(dt) * rng_.gauss();
      ba_(i) += p_.accelBiasWalk * std::sqrt(dt) * rng_.gauss();
    }
    ImuReading r;
    r.timeUs = tUs;
    r.index = count_++;
    for (int i = 0; i < 3; ++i) {
      r.gyro(i) = trueRate(i) + bg_(i) + p_.gyroNoise * rng_.gauss();
      r.accel(i) = specificForce(i) + ba_(i) + p_.accelNoise * rng_.gauss();
    }
    return r;
  }
  /// Clips to the full-scale range.
  void saturate(ImuReading& r) const {
    for (int i = 0; i < 3; ++i) {
      r.gyro(i) = std::clamp(r.gyro(i), -p_.gyroRange, p_.gyroRange);
      r.accel(i) = std::clamp(r.accel(i), -p_.accelRange, p_.accelRange);
    }
  }
  const Vector3<double>& gyroBias() const { return bg_; }
  const Vector3<double>& accelBias() const { return ba_; }

 private:
  SensorProfile p_;
  Rng rng_;
  Vector3<double> bg_{Vector3<double>::Zero()}, ba_{Vector3<double>::Zero()};
  std::int64_t count_{0};
};

template <int N> class Tachometers {
 public:
  Tachometers(const SensorProfile& p, std::uint64_t seed) : p_(p), rng_(seed) {}
  RotorSpeeds<double, N> sample(const RotorSpeeds<double, N>& w) {
    if (p_.tachLagS > 0 && lagged_) {  // called at tachHz
      lag_ += (1.0 - std::exp(-1.0 / (double(p_.tachHz) * p_.tachLagS))) * (w - lag_);
    } else {
      lag_ = w;
      lagged_ = true;
    }
    RotorSpeeds<double, N> m;
    for (int i = 0; i < N; ++i) {
      double v = lag_(i) + p_.tachNoise * rng_.gauss();
      if (p_.tachQuantum > 0) v = p_.tachQuantum * std::round(v / p_.tachQuantum);
      m(i) = std::max(v, 0.0);
    }
    return m;
  }

 private:
  SensorProfile p_;
  Rng rng_;
  RotorSpeeds<double, N> lag_{RotorSpeeds<double, N>::Zero()};  ///< the lagged true speeds
  bool lagged_{false};
};

/// A failed tachometer on one rotor (not an attack: the motor keeps spinning as commanded).
enum class TachometerFaultKind : unsigned char {
  None,
  Zero,   ///< reads 0
  Stuck,  ///< keeps the reading it had when the fault began
  Noisy,  ///< adds white noise of noiseSigma
  Lost    ///< no reading (NaN: the driver marks the rotor's value missing)
};

struct TachometerFault {
  TachometerFaultKind kind{TachometerFaultKind::None};
  int rotor{0};  ///< index, PX4 numbering from 0
  double startS{0};
  double durationS{1e9};
  double noiseSigma{100.0};  ///< rad/s (Noisy)

  static TachometerFault at(TachometerFaultKind kind, int rotor, double startS, double durationS = 1e9) {
    TachometerFault f;
    f.kind = kind;
    f.rotor = rotor;
    f.startS = startS;
    f.durationS = durationS;
    return f;
  }

  bool active(std::int64_t tUs) const {
    const double t = double(tUs) * 1e-6;
    return kind != TachometerFaultKind::None && t >= startS && t < startS + durationS;
  }
  /// Applies the fault to one tachometer sample at tUs (rng: the noise source).
  template <int N> void apply(std::int64_t tUs, RotorSpeeds<double, N>& w, Rng& rng) {
    if (rotor < 0 || rotor >= N || !active(tUs)) {
      held = std::numeric_limits<double>::quiet_NaN();
      return;
    }
    if (std::isnan(held)) held = w(rotor);
    switch (kind) {
      case TachometerFaultKind::Zero:
        w(rotor) = 0;
        break;
      case TachometerFaultKind::Stuck:
        w(rotor) = held;
        break;
      case TachometerFaultKind::Noisy:
        w(rotor) = std::max(0.0, w(rotor) + noiseSigma * rng.gauss());
        break;
      case TachometerFaultKind::Lost:
        w(rotor) = std::numeric_limits<double>::quiet_NaN();
        break;
      case TachometerFaultKind::None:
        break;
    }
  }
  double held{std::numeric_limits<double>::quiet_NaN()};  ///< Stuck: the reading at onset
};

struct GpsFix {
  std::int64_t timeUs{0};  ///< time of validity (when it was measured)
  Vector3<double> p{Vector3<double>::Zero()};
  Vector3<double> v{Vector3<double>::Zero()};
};

/// GPS (or motion capture) with white noise and a fixed delivery latency.
class Gps {
 public:
  static constexpr int kQueue = 64;
  Gps(const SensorProfile& p, std::uint64_t seed) : p_(p), rng_(seed) {}
  /// Measures at tUs; the fix becomes available latency later.
  void measure(std::int64_t tUs, const Vector3<double>& p, const Vector3<double>& v) {
    GpsFix f;
    f.timeUs = tUs;
    for (int i = 0; i < 3; ++i) {
      f.p(i) = p(i) + p_.gpsPosNoise * rng_.gauss();
      f.v(i) = v(i) + p_.gpsVelNoise * rng_.gauss();
    }
    queue_[head_++ % kQueue] = f;
  }
  /// Pops the oldest fix whose latency has elapsed by nowUs.
  bool poll(std::int64_t nowUs, GpsFix* out) {
    if (tail_ == head_) return false;
    const GpsFix& f = queue_[tail_ % kQueue];
    if (nowUs < f.timeUs + p_.gpsLatencyUs) return false;
    *out = f;
    ++tail_;
    return true;
  }

 private:
  SensorProfile p_;
  Rng rng_;
  std::array<GpsFix, kQueue> queue_{};
  std::uint64_t head_{0}, tail_{0};
};

/// 3-axis magnetometer: the earth field (unit strength) in the body frame, turned by a fixed
/// calibration misalignment, plus white noise.
class Magnetometer {
 public:
  Magnetometer(const SensorProfile& p, std::uint64_t seed) : p_(p), rng_(seed) {
    const double d2r = kPi / 180.0;
    field_ = earthMagneticField(p.magInclinationDeg * d2r, p.magDeclinationDeg * d2r);
    Vector3<double> axis(rng_.gauss(), rng_.gauss(), rng_.gauss());
    axis /= std::max(axis.norm(), 1e-12);
    misalignment_ = quatExp(Vector3<double>(axis * (p.magMisalignmentDeg * d2r)));
  }
  Vector3<double> sample(const Quaternion<double>& q) {
    const Vector3<double> b = misalignment_ * (q.conjugate() * field_);
    return b + p_.magNoise * Vector3<double>(rng_.gauss(), rng_.gauss(), rng_.gauss());
  }
  /// The earth field's unit vector (NED) it measures.
  const Vector3<double>& earthField() const { return field_; }

 private:
  SensorProfile p_;
  Rng rng_;
  Vector3<double> field_{Vector3<double>::UnitX()};
  Quaternion<double> misalignment_{Quaternion<double>::Identity()};
};

class Compass {
 public:
  Compass(const SensorProfile& p, std::uint64_t seed) : p_(p), rng_(seed) {}
  double sample(const Quaternion<double>& q) { return wrapPi(yawOf(q) + p_.compassNoise * rng_.gauss()); }

 private:
  SensorProfile p_;
  Rng rng_;
};

}  // namespace mars::sim
