#pragma once
/// @file
/// DAE baseline (after Jeong et al.): a denoising autoencoder over sliding IMU windows that
/// reconstructs the clean gyro and accelerometer sample from the last W (attacked) samples, in
/// front of the standard estimator. Trained with this project's own code (plain MLP, tanh bottleneck,
/// Adam) on simulated attacked flights; training reports train and test MSE.

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <vector>

#include "mars/sim/attacks.hpp"
#include "mars/sim/controller.hpp"
#include "mars/sim/mars_computer.hpp"
#include "mars/sim/plant.hpp"
#include "mars/sim/sensors.hpp"

namespace mars::sim {

/// One training pair: W attacked samples (oldest first) and the clean sample at the newest time.
template <int W> struct DaeSample {
  std::array<double, 6 * W> in{};
  std::array<double, 6> target{};
};

template <int W = 8, int H = 48> class DenoisingAutoencoder {
 public:
  static constexpr int I = 6 * W;
  using In = Eigen::Matrix<double, I, 1>;
  using Out = Eigen::Matrix<double, 6, 1>;

  struct Report {
    double trainMse{0}, testMse{0};  ///< in normalised units (gyro / 1 rad/s, accel / 10 m/s^2)
    double identityTestMse{0};       ///< MSE of passing the attacked newest sample through
    int epochs{0};
    long trainSamples{0}, testSamples{0};
  };

  DenoisingAutoencoder() {
    Rng rng(1234);
    for (int i = 0; i < H; ++i)
      for (int j = 0; j < I; ++j) W1_(i, j) = rng.gauss() * std::sqrt(1.0 / I);
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < H; ++j) W2_(i, j) = rng.gauss() * std::sqrt(1.0 / H);
    b1_.setZero();
    b2_.setZero();
  }

  /// Normalised input/output scaling of raw IMU values.
  static double scaleOf(int channel) { return channel < 3 ? 1.0 : 10.0; }

  Out forward(const In& x) const { return W2_ * (W1_ * x + b1_).array().tanh().matrix() + b2_; }

  /// Normalises a raw channel value and clips it to +-kClip (full-scale readings carry no more).
  static double normalise(double v, int channel) { return std::clamp(v / scaleOf(channel), -kClip, kClip); }
  static constexpr double kClip = 50.0;

  /// Trains with Adam on minibatches; returns the train/test MSE after the last epoch.
  Report train(const std::vector<DaeSample<W>>& train, const std::vector<DaeSample<W>>& test, int epochs = 6,
               double lr = 2e-3, int batch = 32, std::uint64_t seed = 5) {
    Rng rng(seed);
    std::vector<std::size_t> order(train.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    Adam a1{}, a2{};
    Report rep;
    for (int e = 0; e < epochs; ++e) {
      for (std::size_t i = order.size(); i > 1; --i)
        std::swap(order[i - 1], order[std::size_t(rng.uniform() * double(i))]);
      for (std::size_t s = 0; s < order.size(); s += std::size_t(batch)) {
        Eigen::Matrix<double, H, I> gW1 = Eigen::Matrix<double, H, I>::Zero();
        Eigen::Matrix<double, H, 1> gb1 = Eigen::Matrix<double, H, 1>::Zero();
        Eigen::Matrix<double, 6, H> gW2 = Eigen::Matrix<double, 6, H>::Zero();
        Out gb2 = Out::Zero();
        const std::size_t end = std::min(order.size(), s + std::size_t(batch));
        for (std::size_t k = s; k < end; ++k) {
          const DaeSample<W>& d = train[order[k]];
          const In x = Eigen::Map<const In>(d.in.data());
          const Eigen::Matrix<double, H, 1> h = (W1_ * x + b1_).array().tanh().matrix();
          const Out y = W2_ * h + b2_;
          const Out g = 2.0 * (y - Eigen::Map<const Out>(d.target.data())) / 6.0;
          gW2 += g * h.transpose();
          gb2 += g;
          const Eigen::Matrix<double, H, 1> gh =
              (W2_.transpose() * g).cwiseProduct((1.0 - h.array().square()).matrix());
          gW1 += gh * x.transpose();
          gb1 += gh;
        }
        const double n = double(end - s);
        a1.step(W1_, b1_, gW1 / n, gb1 / n, lr);
        a2.step(W2_, b2_, gW2 / n, gb2 / n, lr);
      }
      rep.epochs = e + 1;
    }
    rep.trainMse = mse(train);
    rep.testMse = mse(test);
    rep.trainSamples = long(train.size());
    rep.testSamples = long(test.size());
    double id = 0;
    for (const auto& d : test)
      for (int c = 0; c < 6; ++c)
        id += std::pow(d.in[std::size_t(6 * (W - 1) + c)] - d.target[std::size_t(c)], 2) / 6.0;
    rep.identityTestMse = test.empty() ? 0 : id / double(test.size());
    return rep;
  }

  double mse(const std::vector<DaeSample<W>>& set) const {
    double s = 0;
    for (const auto& d : set)
      s += (forward(Eigen::Map<const In>(d.in.data())) - Eigen::Map<const Out>(d.target.data())).squaredNorm() / 6.0;
    return set.empty() ? 0 : s / double(set.size());
  }

 private:
  struct Adam {
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic> mW, vW;
    Eigen::Matrix<double, Eigen::Dynamic, 1> mb, vb;
    int t{0};
    template <typename MW, typename MB, typename GW, typename GB>
    void step(MW& Wt, MB& bt, const GW& gW, const GB& gb, double lr) {
      if (t == 0) {
        mW = vW = decltype(mW)::Zero(Wt.rows(), Wt.cols());
        mb = vb = decltype(mb)::Zero(bt.rows());
      }
      ++t;
      const double b1 = 0.9, b2 = 0.999, c1 = 1.0 - std::pow(b1, t), c2 = 1.0 - std::pow(b2, t);
      mW = b1 * mW + (1 - b1) * gW;
      vW = b2 * vW + (1 - b2) * gW.cwiseAbs2();
      mb = b1 * mb + (1 - b1) * gb;
      vb = b2 * vb + (1 - b2) * gb.cwiseAbs2();
      Wt.array() -= lr * (mW.array() / c1) / ((vW.array() / c2).sqrt() + 1e-8);
      bt.array() -= lr * (mb.array() / c1) / ((vb.array() / c2).sqrt() + 1e-8);
    }
  };

  Eigen::Matrix<double, H, I> W1_;
  Eigen::Matrix<double, H, 1> b1_;
  Eigen::Matrix<double, 6, H> W2_;
  Out b2_;
};

/// Simulated training data: the vehicle hovers (with random set-point jumps) under ground-truth
/// control while the IMU is attacked in the middle third of the flight (kind None: a clean
/// flight); pairs of attacked windows and clean samples. Training needs plenty of clean flights
/// too, or the denoiser is not accurate enough to fly on without attack.
template <int W>
void collectDaeData(const Airframe<double, 4>& af, AttackKind kind, std::uint64_t seed, double seconds,
                    std::vector<DaeSample<W>>* out) {
  const SensorProfile sp = SensorProfile::sitl();
  Plant<4> plant(af, {}, seed);
  ImuSensor imu(sp, substream(seed, 2));
  AttackConfig ac = AttackConfig::paper(kind, seconds / 3.0, seconds / 3.0);  // clean, attacked, clean
  AttackInjector attack(ac, sp, substream(seed, 3));
  CascadeController<4> ctrl(af);
  RigidBodyState<double> x0;
  x0.p = Vector3<double>(0, 0, -10);
  plant.reset(x0, RotorSpeeds<double, 4>::Constant(af.hoverSpeed()));
  Rng rng(seed);
  Setpoint sp0;
  sp0.p = x0.p;
  std::array<double, 6 * W> window{};
  const long steps = long(seconds * sp.baseHz);
  for (long k = 0; k < steps; ++k) {
    const std::int64_t t = k * sp.basePeriodUs();
    if (k % 2000 == 0) sp0.p = x0.p + Vector3<double>(rng.gauss(), rng.gauss(), 0.3 * rng.gauss());  // excite
    Estimate<double> e;
    e.p = plant.state().p;
    e.v = plant.state().v;
    e.q = plant.state().q;
    e.Omega = plant.state().Omega;
    if (k % 20 == 0) ctrl.positionStep(e, sp0, 0.02);
    if (k % 4 == 0) {
      plant.command(ctrl.attitudeRateStep(e, 0.004));
      const Vector3<double> f = plant.specificForce();
      ImuReading r = imu.sample(t, plant.state().Omega, f);
      attack.apply(r);
      imu.saturate(r);
      std::rotate(window.begin(), window.begin() + 6, window.end());
      for (int c = 0; c < 6; ++c)
        window[std::size_t(6 * (W - 1) + c)] =
            DenoisingAutoencoder<W>::normalise(c < 3 ? r.gyro(c) : r.accel(c - 3), c);
      if (k / 4 >= W) {
        DaeSample<W> s;
        s.in = window;
        for (int c = 0; c < 6; ++c)
          s.target[std::size_t(c)] = (c < 3 ? plant.state().Omega(c) : f(c - 3)) / DenoisingAutoencoder<W>::scaleOf(c);
        out->push_back(s);
      }
    }
    plant.step(sp.basePeriodUs());
  }
}

/// DAE baseline: the denoised IMU feeds the standard estimator once MARS raises the alarm (or
/// always when alwaysEngaged); the rest of the time the raw IMU does.
template <int N, int W = 8, int H = 48> class DaeComputer : public MarsComputer<N> {
 public:
  DaeComputer(const typename MarsComputer<N>::Pipeline::Params& p,
              std::shared_ptr<const DenoisingAutoencoder<W, H>> dae, const StandardParams<double>& sp = {},
              bool alwaysEngaged = false)
      : MarsComputer<N>(p), dae_(std::move(dae)), est_(sp), always_(alwaysEngaged) {}
  void start(std::int64_t tUs, const RigidBodyState<double>& x0) override {
    MarsComputer<N>::start(tUs, x0);
    startOnTruth(est_, tUs, x0);
    window_.setZero();
  }
  void onImu(const ImuReading& r, bool delivered) override {
    MarsComputer<N>::onImu(r, delivered);
    if (!delivered) return;
    window_.head(6 * (W - 1)) = window_.tail(6 * (W - 1)).eval();
    for (int c = 0; c < 6; ++c)
      window_(6 * (W - 1) + c) = DenoisingAutoencoder<W, H>::normalise(c < 3 ? r.gyro(c) : r.accel(c - 3), c);
    ImuSample<double> s{r.gyro, r.accel};
    if (++count_ >= W && engaged()) {
      const auto y = dae_->forward(window_);
      s.gyro = y.template head<3>() * DenoisingAutoencoder<W, H>::scaleOf(0);
      s.accel = y.template tail<3>() * DenoisingAutoencoder<W, H>::scaleOf(3);
    }
    est_.predict(r.timeUs, s);
  }
  void onGps(const GpsFix& f) override {
    MarsComputer<N>::onGps(f);
    est_.updatePositionVelocity(f.timeUs, f.p, f.v);
  }
  void onCompass(std::int64_t tUs, double psi) override {
    MarsComputer<N>::onCompass(tUs, psi);
    est_.updateHeading(tUs, psi);
  }
  Estimate<double> estimate() const override { return est_.estimate(); }
  int rateLoopHz() const override { return 250; }
  MissionOverride missionOverride() const override { return MissionOverride::None; }
  bool engaged() const {
    return always_ || this->lastOutput().policy.mode != RecoveryMode::Nominal || this->lastOutput().alarm;
  }

 private:
  std::shared_ptr<const DenoisingAutoencoder<W, H>> dae_;
  StandardEstimator<double> est_;
  typename DenoisingAutoencoder<W, H>::In window_{DenoisingAutoencoder<W, H>::In::Zero()};
  long count_{0};
  bool always_;
};

}  // namespace mars::sim
