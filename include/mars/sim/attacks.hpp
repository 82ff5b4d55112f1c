#pragma once
/// @file
/// IMU attack injectors (paper appendix A and Table 9): acoustic-resonance DoS,
/// Side-Swing and Switch with sampling drift, EMI saturation, amplitude-modulated Step and Ramp
/// variants, and beyond the paper EMI packet loss (held or dropped samples) and bit flips.
/// Every injector is deterministic from its seed.
///
/// Acoustic model: V[i] = A[i] sin(Phi[i]), the aliased phase advancing by 2 pi nu / F_s per
/// sample plus a sampling-drift jitter: Phi[i] = Phi[i-1] + 2 pi nu (1/F_s + d_i), d_i ~ N(0,
/// sigma_drift). The drift makes the phase a random walk, which broadens the spectral line at
/// nu (about sigma_phase^2 F_s / (2 pi) Hz wide) as real sampling-clock jitter does.

#include <cmath>
#include <cstdint>
#include <cstring>

#include "mars/sim/random.hpp"
#include "mars/sim/sensors.hpp"

namespace mars::sim {

enum class AttackKind : unsigned char {
  None,
  AcousticDoS,        ///< un-modulated resonance injection
  AcousticSideSwing,  ///< keeps one sign of the oscillation, zeroes the other half
  AcousticSwitch,     ///< flips the unwanted half: a one-signed |sin|
  EmiSaturation,      ///< readings driven to the full-scale limits
  EmiPacketHold,      ///< packets lost: the last good sample is repeated
  EmiPacketDrop,      ///< packets lost: no sample is delivered
  EmiBitFlip,         ///< random bits of the 16-bit raw sample flipped
  BiasRamp            ///< stealthy: an additive offset on one axis growing at biasSlope per second
};

inline const char* toString(AttackKind k) {
  switch (k) {
    case AttackKind::None:
      return "none";
    case AttackKind::AcousticDoS:
      return "AR-DoS";
    case AttackKind::AcousticSideSwing:
      return "AR-Side-Swing";
    case AttackKind::AcousticSwitch:
      return "AR-Switch";
    case AttackKind::EmiSaturation:
      return "EMI-Saturation";
    case AttackKind::EmiPacketHold:
      return "EMI-PacketHold";
    case AttackKind::EmiPacketDrop:
      return "EMI-PacketDrop";
    case AttackKind::EmiBitFlip:
      return "EMI-BitFlip";
    case AttackKind::BiasRamp:
      return "bias-ramp";
  }
  return "?";
}

enum class Modulation : unsigned char {
  Constant,  ///< full amplitude
  Step,      ///< amplitude k * A
  Ramp       ///< amplitude rising linearly from 0 to k * A over rampSeconds
};

struct AttackConfig {
  AttackKind kind{AttackKind::None};
  bool onGyro{true}, onAccel{true};  ///< targets (all three axes of each)
  double startS{0};                  ///< attack start, s
  double durationS{1e9};             ///< s
  double burstPeriodS{0};            ///< > 0: repeated impulsive events of burstOnS every period
  double burstOnS{0.5};
  double accelAmplitude{100.0};  ///< A_acc, m/s^2 (acoustic); EMI saturation uses the range
  double gyroAmplitude{10.0};    ///< A_gyro, rad/s
  double aliasedHz{100.0};       ///< nu, Hz
  double driftSigmaS{500e-6};    ///< sampling drift sigma, s
  bool positiveSide{true};       ///< Side-Swing/Switch keep the positive half
  Modulation modulation{Modulation::Constant};
  double k{1.0};  ///< Step/Ramp scaling factor
  double rampSeconds{10.0};
  double bitFlipProbability{0.05};  ///< per sample and axis
  int biasAxis{0};                  ///< BiasRamp: 0-2 gyro x, y, z; 3-5 accelerometer x, y, z (body FRD)
  double biasSlope{0.01};           ///< BiasRamp: rad/s per s (gyro) or m/s^2 per s (accelerometer)

  /// A slowly growing additive bias on one IMU axis (BiasRamp) from startS.
  static AttackConfig biasRamp(int axis, double slope, double startS, double durationS = 1e9) {
    AttackConfig c;
    c.kind = AttackKind::BiasRamp;
    c.biasAxis = axis;
    c.biasSlope = slope;
    c.startS = startS;
    c.durationS = durationS;
    return c;
  }

  /// EMI packet loss from startS: one gap of durationS, or (periodS > 0) onS of every periodS.
  static AttackConfig imuLoss(double startS, double durationS, double periodS = 0, double onS = 0) {
    AttackConfig c;
    c.kind = AttackKind::EmiPacketDrop;
    c.startS = startS;
    c.durationS = durationS;
    c.burstPeriodS = periodS;
    c.burstOnS = onS;
    return c;
  }

  /// The paper's four attack profiles (Table 9) starting at startS.
  static AttackConfig paper(AttackKind kind, double startS, double durationS = 1e9) {
    AttackConfig c;
    c.kind = kind;
    c.startS = startS;
    c.durationS = durationS;
    return c;
  }
};

/// Applies one AttackConfig to an IMU stream (call for every sample, attack active or not).
class AttackInjector {
 public:
  AttackInjector(const AttackConfig& c, const SensorProfile& p, std::uint64_t seed) : c_(c), p_(p), rng_(seed) {
    phase_ = 2.0 * kPi * rng_.uniform();  // phi_0
  }

  /// Whether the attack is active at time tUs.
  bool active(std::int64_t tUs) const {
    if (c_.kind == AttackKind::None) return false;
    const double t = double(tUs) * 1e-6;
    if (t < c_.startS || t >= c_.startS + c_.durationS) return false;
    if (c_.burstPeriodS > 0) return std::fmod(t - c_.startS, c_.burstPeriodS) < c_.burstOnS;
    return true;
  }

  /// Modulated amplitude factor at time t (1 for Constant).
  double amplitudeScale(std::int64_t tUs) const {
    switch (c_.modulation) {
      case Modulation::Constant:
        return 1.0;
      case Modulation::Step:
        return c_.k;
      case Modulation::Ramp: {
        const double t = double(tUs) * 1e-6 - c_.startS;
        return c_.k * std::clamp(t / c_.rampSeconds, 0.0, 1.0);
      }
    }
    return 1.0;
  }

  /// Corrupts r in place; returns false when the sample is lost (EmiPacketDrop).
  bool apply(ImuReading& r) {
    // The oscillation runs whether or not it is injected, so phase is continuous across bursts.
    const double dtS = 1.0 / p_.imuHz + c_.driftSigmaS * rng_.gauss();
    phase_ = std::fmod(phase_ + 2.0 * kPi * c_.aliasedHz * dtS, 2.0 * kPi);
    const bool on = active(r.timeUs);
    if (!on) {
      last_ = r;
      return true;
    }
    const double scale = amplitudeScale(r.timeUs);
    switch (c_.kind) {
      case AttackKind::None:
        break;
      case AttackKind::AcousticDoS:
      case AttackKind::AcousticSideSwing:
      case AttackKind::AcousticSwitch: {
        // each axis sees the same resonance with its own fixed phase offset
        for (int i = 0; i < 3; ++i) {
          const double wi = shape(std::sin(phase_ + axisPhase(i)));
          if (c_.onAccel) r.accel(i) += scale * c_.accelAmplitude * wi;
          if (c_.onGyro) r.gyro(i) += scale * c_.gyroAmplitude * wi;
        }
        break;
      }
      case AttackKind::EmiSaturation:
        // "infinite frequency": each sample pinned to +full scale or -full scale at random
        for (int i = 0; i < 3; ++i) {
          if (c_.onAccel) r.accel(i) = (rng_.uniform() < 0.5 ? -1.0 : 1.0) * p_.accelRange;
          if (c_.onGyro) r.gyro(i) = (rng_.uniform() < 0.5 ? -1.0 : 1.0) * p_.gyroRange;
        }
        break;
      case AttackKind::EmiPacketHold:
        if (c_.onAccel) r.accel = last_.accel;
        if (c_.onGyro) r.gyro = last_.gyro;
        return true;
      case AttackKind::EmiPacketDrop:
        return false;
      case AttackKind::EmiBitFlip:
        for (int i = 0; i < 3; ++i) {
          if (c_.onAccel) r.accel(i) = flip(r.accel(i), p_.accelRange);
          if (c_.onGyro) r.gyro(i) = flip(r.gyro(i), p_.gyroRange);
        }
        break;
      case AttackKind::BiasRamp: {
        const double b = c_.biasSlope * (double(r.timeUs) * 1e-6 - c_.startS);
        if (c_.biasAxis >= 0 && c_.biasAxis < 3)
          r.gyro(c_.biasAxis) += b;
        else if (c_.biasAxis >= 3 && c_.biasAxis < 6)
          r.accel(c_.biasAxis - 3) += b;
        break;
      }
    }
    return true;
  }

  const AttackConfig& config() const { return c_; }

 private:
  static double axisPhase(int i) { return 2.0943951023931953 * i; }  // 0, 120, 240 deg
  double shape(double s) const {
    switch (c_.kind) {
      case AttackKind::AcousticSideSwing:
        return c_.positiveSide ? std::max(s, 0.0) : std::min(s, 0.0);
      case AttackKind::AcousticSwitch:
        return c_.positiveSide ? std::abs(s) : -std::abs(s);
      default:
        return s;
    }
  }
  /// With probability bitFlipProbability, flips one random bit of the 16-bit two's-complement
  /// raw value (full scale = range).
  double flip(double v, double range) {
    if (rng_.uniform() >= c_.bitFlipProbability) return v;
    const double lsb = range / 32767.0;
    const std::int16_t raw = std::int16_t(std::clamp(std::lround(v / lsb), -32767l, 32767l));
    std::uint16_t bits;
    std::memcpy(&bits, &raw, sizeof bits);
    bits ^= std::uint16_t(1u << (next() % 16));
    std::int16_t out;
    std::memcpy(&out, &bits, sizeof out);
    return double(out) * lsb;
  }
  std::uint64_t next() { return rng_.next(); }

  AttackConfig c_;
  SensorProfile p_;
  Rng rng_;
  double phase_{0};
  ImuReading last_{};
};

}  // namespace mars::sim
