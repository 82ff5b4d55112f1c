// Each attack's injected signal matches its formula (paper appendix A, Table 9).
#include <gtest/gtest.h>

#include <complex>
#include <vector>

#include <mars/sim.hpp>

namespace {
using namespace mars;
using namespace mars::sim;

/// Runs an injector over n zero-valued IMU samples at 250 Hz; returns accel x and gyro x.
struct Capture {
  std::vector<double> acc, gyro;
  std::vector<bool> delivered;
};
Capture capture(const AttackConfig& c, int n, std::uint64_t seed = 9, ImuReading base = {}) {
  const SensorProfile p = SensorProfile::sitl();
  AttackInjector inj(c, p, seed);
  Capture out;
  for (int i = 0; i < n; ++i) {
    ImuReading r = base;
    r.index = i;
    r.timeUs = std::int64_t(i) * 4000;
    const bool d = inj.apply(r);
    out.acc.push_back(r.accel.x());
    out.gyro.push_back(r.gyro.x());
    out.delivered.push_back(d);
  }
  return out;
}

/// Power spectrum (|DFT|^2) at 0.5 Hz resolution over 0..125 Hz.
std::vector<double> spectrum(const std::vector<double>& x, double fs) {
  const int n = int(x.size());
  std::vector<double> p;
  for (double f = 0; f <= fs / 2; f += 0.5) {
    std::complex<double> s = 0;
    for (int i = 0; i < n; ++i) s += x[i] * std::polar(1.0, -2.0 * kPi * f * i / fs);
    p.push_back(std::norm(s));
  }
  return p;
}
double bandPower(const std::vector<double>& p, double f0, double halfWidth) {
  double s = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (std::abs(0.5 * double(i) - f0) <= halfWidth) s += p[i];
  return s;
}
double total(const std::vector<double>& p) {
  double s = 0;
  for (double v : p) s += v;
  return s;
}

TEST(Attacks, AcousticDosPeaksAtAliasedFrequencyBroadenedByDrift) {
  AttackConfig c = AttackConfig::paper(AttackKind::AcousticDoS, 0.0);
  const Capture a = capture(c, 2000);
  const std::vector<double> p = spectrum(a.acc, 250.0);
  std::size_t peak = 0;
  for (std::size_t i = 1; i < p.size(); ++i)
    if (p[i] > p[peak]) peak = i;
  EXPECT_NEAR(0.5 * double(peak), 100.0, 3.0);
  // Amplitude: RMS of A sin is A / sqrt(2).
  double ms = 0;
  for (double v : a.acc) ms += v * v;
  EXPECT_NEAR(std::sqrt(ms / a.acc.size()), 100.0 / std::sqrt(2.0), 1.0);
  for (double v : a.acc) EXPECT_LE(std::abs(v), 100.0 + 1e-9);
  for (double v : a.gyro) EXPECT_LE(std::abs(v), 10.0 + 1e-9);
  // Broadened: most power within +-20 Hz of 100 Hz, but clearly less within +-1 Hz than a
  // drift-free line, which keeps nearly all of it there.
  const double broad = bandPower(p, 100.0, 20.0) / total(p);
  const double narrow = bandPower(p, 100.0, 1.0) / total(p);
  c.driftSigmaS = 0;
  const std::vector<double> p0 = spectrum(capture(c, 2000).acc, 250.0);
  const double narrow0 = bandPower(p0, 100.0, 1.0) / total(p0);
  std::printf("power near 100 Hz: +-20 Hz %.2f, +-1 Hz %.2f (without drift %.2f)\n", broad, narrow, narrow0);
  EXPECT_GT(broad, 0.8);
  EXPECT_GT(narrow0, 0.9);
  EXPECT_LT(narrow, 0.5 * narrow0);
}

TEST(Attacks, SideSwingIsOneSigned) {
  AttackConfig c = AttackConfig::paper(AttackKind::AcousticSideSwing, 0.0);
  Capture a = capture(c, 1000);
  int zeros = 0;
  for (double v : a.acc) {
    EXPECT_GE(v, 0.0);
    zeros += v == 0.0;
  }
  EXPECT_NEAR(zeros / 1000.0, 0.5, 0.1);  // the unwanted half is zeroed
  c.positiveSide = false;
  a = capture(c, 1000);
  for (double v : a.gyro) EXPECT_LE(v, 0.0);
}

TEST(Attacks, SwitchFlipsTheUnwantedHalf) {
  const AttackConfig c = AttackConfig::paper(AttackKind::AcousticSwitch, 0.0);
  const Capture a = capture(c, 1000);
  double mean = 0;
  for (double v : a.acc) {
    EXPECT_GE(v, 0.0);
    mean += v / 1000.0;
  }
  EXPECT_NEAR(mean, 2.0 / kPi * 100.0, 5.0);  // mean of A |sin|
}

TEST(Attacks, EmiSaturationPinsReadingsToTheRangeLimits) {
  const AttackConfig c = AttackConfig::paper(AttackKind::EmiSaturation, 0.0);
  const Capture a = capture(c, 500);
  int pos = 0;
  for (std::size_t i = 0; i < a.acc.size(); ++i) {
    EXPECT_EQ(std::abs(a.acc[i]), 300.0);
    EXPECT_EQ(std::abs(a.gyro[i]), 70.0);
    pos += a.acc[i] > 0;
  }
  EXPECT_NEAR(pos / 500.0, 0.5, 0.1);
}

TEST(Attacks, StepAndRampModulateTheAmplitude) {
  AttackConfig c = AttackConfig::paper(AttackKind::AcousticDoS, 0.0);
  c.modulation = Modulation::Step;
  c.k = 0.2;
  double peak = 0;
  for (double v : capture(c, 1000).acc) peak = std::max(peak, std::abs(v));
  EXPECT_LE(peak, 20.0 + 1e-9);
  EXPECT_GT(peak, 18.0);
  c.modulation = Modulation::Ramp;
  c.k = 1.0;
  c.rampSeconds = 2.0;  // 500 samples
  const Capture r = capture(c, 1000);
  double early = 0, late = 0;
  for (int i = 0; i < 100; ++i) early = std::max(early, std::abs(r.acc[i]));
  for (int i = 600; i < 1000; ++i) late = std::max(late, std::abs(r.acc[i]));
  EXPECT_LE(early, 100.0 * 100 / 500.0 + 1e-9);
  EXPECT_GT(late, 95.0);
}

TEST(Attacks, StartDurationAndBursts) {
  AttackConfig c = AttackConfig::paper(AttackKind::EmiSaturation, 1.0, 3.0);
  c.burstPeriodS = 1.0;
  c.burstOnS = 0.5;
  AttackInjector inj(c, SensorProfile::sitl(), 1);
  EXPECT_FALSE(inj.active(999000));
  EXPECT_TRUE(inj.active(1000000));
  EXPECT_TRUE(inj.active(1499000));
  EXPECT_FALSE(inj.active(1500000));
  EXPECT_TRUE(inj.active(2000000));
  EXPECT_FALSE(inj.active(4000000));  // duration over
}

TEST(Attacks, PacketLossHoldsOrDropsAndBitFlipsCorrupt) {
  ImuReading base;
  base.accel = Vector3<double>(0.5, -0.2, -9.8);
  AttackConfig c = AttackConfig::paper(AttackKind::EmiPacketDrop, 0.0);
  const Capture d = capture(c, 10, 3, base);
  for (bool b : d.delivered) EXPECT_FALSE(b);
  // hold: readings freeze at the last pre-attack sample
  c = AttackConfig::paper(AttackKind::EmiPacketHold, 0.02);
  const SensorProfile p = SensorProfile::sitl();
  AttackInjector hold(c, p, 3);
  for (int i = 0; i < 20; ++i) {
    ImuReading r;
    r.timeUs = i * 4000;
    r.accel = Vector3<double>(double(i), 0, 0);
    hold.apply(r);
    EXPECT_EQ(r.accel.x(), i < 5 ? double(i) : 4.0);
  }
  c = AttackConfig::paper(AttackKind::EmiBitFlip, 0.0);
  c.bitFlipProbability = 1.0;
  const Capture b = capture(c, 200, 3, base);
  int changed = 0;
  for (double v : b.acc) changed += std::abs(v - 0.5) > 300.0 / 32767.0;
  EXPECT_GT(changed, 100);  // most flips move the value by more than one LSB
}

TEST(Attacks, DeterministicFromSeed) {
  const AttackConfig c = AttackConfig::paper(AttackKind::AcousticDoS, 0.0);
  EXPECT_EQ(capture(c, 300, 5).acc, capture(c, 300, 5).acc);
  EXPECT_NE(capture(c, 300, 5).acc, capture(c, 300, 6).acc);
}
}  // namespace
