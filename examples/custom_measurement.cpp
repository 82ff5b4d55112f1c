// Adding a sensor mars does not ship: a barometer, fused into both estimators through
// Mars::onMeasurement. The model is a few lines (mars/concepts.hpp has the contract); its
// predict() is a template over the state, so one model serves the resilient and the standard
// estimator. The simulator has no barometer, so this example's flight computer samples one from
// the truth channel (50 Hz, 0.1 m noise), as a driver would deliver it.
//
// The flight: an x500 hovers at 10 m; GPS is lost from t = 10 s to t = 30 s (the compass stays).
// Without the barometer nothing measures altitude during the outage: the standard estimator
// drifts on its accelerometer, the resilient one (no IMU, attitude lost without fixes) much
// further; with it, both are held. Exit status 1 when the barometer does not bound the altitude error or a fusion call
// returns a status the example does not expect.
#include <cmath>
#include <cstdio>
#include <random>

#include <mars/sim.hpp>

namespace {
using namespace mars;
using namespace mars::sim;

/// Barometric altitude above the take-off reference, h = h0 - p_z (m, NED: up is -z).
template <typename Scalar> struct Barometer {
  static constexpr int Dim = 1;
  using Measurement = Eigen::Matrix<Scalar, 1, 1>;
  Scalar h0{0};  ///< altitude of the NED origin above the barometer's reference, m

  template <typename State> Measurement predict(const State& x, Eigen::Matrix<Scalar, 1, State::DoF>* H) const {
    if (H) {
      H->setZero();
      (*H)(0, State::kPos + 2) = Scalar(-1);  // dh/dp_z
    }
    return Measurement(h0 - x.p.z());
  }
  Measurement residual(const Measurement& z, const Measurement& zHat) const { return z - zHat; }
  bool finite(const Measurement& z) const { return z.allFinite(); }
};

struct Stats {
  double worstStandard{0}, worstResilient{0};  ///< largest |altitude error| during the outage, m
  long fused{0}, refused{0};                   ///< barometer samples, per estimator
};

/// MarsComputer plus a barometer at 50 Hz; records both estimators' altitude error in the outage.
class BaroComputer : public MarsComputer<4> {
 public:
  BaroComputer(const MarsParams<double, 4>& p, bool barometer, double outageFrom, double outageTo, Stats* stats)
      : MarsComputer<4>(p), baro_(barometer), from_(outageFrom), to_(outageTo), stats_(stats) {
    MeasurementChannel<double> ch;
    ch.gate = 10.83;  // 1 dof, false rejection 1e-3
    channels_ = SensorChannels<double>(ch);
  }
  void onTruth(const RigidBodyState<double>& x, const RotorSpeeds<double, 4>& w) override {
    MarsComputer<4>::onTruth(x, w);
    trueDown_ = x.p.z();  // the barometer's physics; the pipeline never sees it
  }
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    MarsComputer<4>::onTachometers(tUs, w);
    if (baro_ && tUs >= nextBaroUs_) {
      nextBaroUs_ = tUs + 20000;
      const Eigen::Matrix<double, 1, 1> z(kH0 - trueDown_ + 0.1 * noise_(rng_));
      const Eigen::Matrix<double, 1, 1> R(0.1 * 0.1);
      const FusionStatus s = pipeline().onMeasurement(tUs, Barometer<double>{kH0}, z, R, channels_);
      for (Status e : {s.resilient, s.standard}) {
        if (accepted(e))
          ++stats_->fused;
        else if (e == Status::Rejected)
          ++stats_->refused;
        else
          unexpected = true;  // a clean barometer: anything else is a bug
      }
    }
    const double t = double(tUs) * 1e-6;
    if (t >= from_ && t < to_) {
      stats_->worstStandard =
          std::fmax(stats_->worstStandard, std::fabs(pipeline().standard().estimate().p.z() - trueDown_));
      stats_->worstResilient =
          std::fmax(stats_->worstResilient, std::fabs(pipeline().resilient().estimate().p.z() - trueDown_));
    }
  }
  bool unexpected{false};

 private:
  static constexpr double kH0 = 120.0;
  bool baro_;
  double from_, to_;
  Stats* stats_;
  SensorChannels<double> channels_{};
  double trueDown_{0};
  std::int64_t nextBaroUs_{0};
  std::mt19937 rng_{3};
  std::normal_distribution<double> noise_{0.0, 1.0};
};
}  // namespace

int main() {
  const auto af = x500<double>();
  MarsParams<double, 4> mp;
  mp.resilient.airframe = af;
  TrialConfig cfg;
  cfg.durationS = 40;
  cfg.outage.startS = 10;
  cfg.outage.durationS = 20;
  cfg.outage.compass = false;  // GPS only
  std::printf("x500 hover at 10 m, GPS lost from 10 s to 30 s\n");
  std::printf("%-16s | %-9s | %-31s | %s\n", "", "crashed", "worst altitude error standard", "resilient");
  Stats with, without;
  bool ok = true;
  for (bool baro : {false, true}) {
    Stats& s = baro ? with : without;
    Mission m = Mission::hover(cfg.start, 1.0);
    BaroComputer fc(mp, baro, 10.0, 30.0, &s);
    const TrialResult r = runTrial(af, cfg, m, fc);
    ok = ok && !r.crashed && !fc.unexpected;
    std::printf("%-16s | %-9s | %27.2f m | %7.2f m\n", baro ? "with barometer" : "GPS only", r.crashed ? "yes" : "no",
                s.worstStandard, s.worstResilient);
  }
  std::printf("barometer samples fused %ld, gated %ld (both estimators)\n", with.fused, with.refused);
  // the barometer (0.1 m noise) bounds the standard estimator's altitude error; the resilient
  // estimate, which has no IMU, loses its attitude without fixes (Mars pauses detection then),
  // and the barometer still holds its altitude to a small fraction of the unaided drift
  ok = ok && with.worstStandard < 0.3 && with.worstStandard < without.worstStandard &&
       with.worstResilient < 0.1 * without.worstResilient;
  std::printf("%s\n", ok ? "barometer holds the altitude through the outage" : "FAILED");
  return ok ? 0 : 1;
}
