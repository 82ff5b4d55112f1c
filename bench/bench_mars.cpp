// Per-step costs of every MARS component, in float and double, beside a dynamic-size reference.
#include <benchmark/benchmark.h>

#include <chrono>

#include <mars/mars.hpp>

#include "reference_rse.hpp"

namespace {
using namespace mars;

template <typename S> Quadrotor<S> af() { return x500<S>(); }
template <typename S> RotorSpeeds<S, 4> hoverW() { return RotorSpeeds<S, 4>::Constant(x500<S>().hoverSpeed()); }

void rate(benchmark::State& st) {
  st.counters["steps_per_s"] = benchmark::Counter(double(st.iterations()), benchmark::Counter::kIsRate);
}

template <typename S> void BM_RotorWrenchNearHover(benchmark::State& st) {
  const auto a = af<S>();
  RotorSpeeds<S, 4> w = hoverW<S>();
  Vector3<S> v(S(1), S(0.5), S(0));
  for (auto _ : st) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(netWrenchNearHover(a, w, v));
  }
  rate(st);
}
/// The wrench with its rotor-speed Jacobian, as the RSE forms it: direct model and precomputed map.
template <typename S> void BM_RotorWrenchJacobianDirect(benchmark::State& st) {
  const auto a = af<S>();
  RotorSpeeds<S, 4> w = hoverW<S>();
  Vector3<S> v(S(1), S(0.5), S(0));
  Eigen::Matrix<S, 6, 4> G;
  for (auto _ : st) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(netWrenchNearHover(a, w, v, G));
    benchmark::DoNotOptimize(G.data());
  }
  rate(st);
}
template <typename S> void BM_RotorWrenchJacobianMap(benchmark::State& st) {
  const NearHoverWrenchMap<S, 4> map(af<S>());
  RotorSpeeds<S, 4> w = hoverW<S>();
  Vector3<S> v(S(1), S(0.5), S(0));
  Eigen::Matrix<S, 6, 4> G;
  for (auto _ : st) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(map(w, v, G));
    benchmark::DoNotOptimize(G.data());
  }
  rate(st);
}
template <typename S> void BM_RotorWrenchFull(benchmark::State& st) {
  const auto a = af<S>();
  RotorSpeeds<S, 4> w = hoverW<S>();
  Vector3<S> v(S(1), S(0.5), S(0)), Om(S(0.1), S(0), S(0.2));
  for (auto _ : st) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(netWrenchFull(a, w, v, Om));
  }
  rate(st);
}

/// The RSE, disturbance-aware (21 states, default) or the paper's (Rse = PaperResilientEstimator);
/// Interval > 0 sets RseParams::propagationInterval (1: the covariance every prediction).
template <typename S, typename Rse = ResilientEstimator<S, 4>, int Interval = 0> Rse rse() {
  RseParams<S, 4> p;
  p.airframe = af<S>();
  if (Interval > 0) p.propagationInterval = Interval;
  if (Rse::kDelay > 0) p.aiding.fixDelayS = S(0.1);  // a delay line: the horizon 100 ms behind
  Rse r(p);
  r.initializeStationary(0, Vector3<S>(0, 0, -5), S(0.1));
  return r;
}

/// The estimator benchmarks fly an aided hover: tachometer samples every 4 ms, a position and
/// velocity fix every 12 of them (about 20 Hz), every status checked (a refused call fails the
/// benchmark). Each iteration times one call with steady_clock (manual time; the clock reads add a
/// few tens of ns), the rest of the flight runs between the timed calls. Without the fixes the
/// covariance of an unaided hover grows until it overflows (46 s in float, 383 s in double) and
/// every later call is refused cheaply: the figures before this change timed mostly refusals.
constexpr int kTicksPerFix = 12;
template <typename F> double timed(F&& f, Status& s) {
  const auto t0 = std::chrono::steady_clock::now();
  s = f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
template <typename S, typename Rse> bool aidedTick(benchmark::State& st, Rse& r, std::int64_t& t, int& tick) {
  t += 4000;
  if (++tick == kTicksPerFix) {
    tick = 0;
    // with a delayed horizon the fix is as late as the horizon (a GPS 100 ms late)
    const std::int64_t late = Rse::kDelay > 0 ? 100000 : 4000;
    if (t > late && !accepted(r.updatePositionVelocity(t - late, Vector3<S>(0, 0, -5), Vector3<S>::Zero()))) {
      st.SkipWithError("a fix was refused");
      return false;
    }
  }
  return true;
}

template <typename S, typename Rse = ResilientEstimator<S, 4>, int Interval = 0>
void BM_RsePredict(benchmark::State& st) {
  auto r = rse<S, Rse, Interval>();
  const RotorSpeeds<S, 4> w = hoverW<S>();
  std::int64_t t = 0;
  int tick = 0;
  for (auto _ : st) {
    if (!aidedTick<S>(st, r, t, tick)) break;
    Status s;
    st.SetIterationTime(timed([&] { return r.predict(t, w); }, s));
    if (!accepted(s)) {
      st.SkipWithError("a prediction was refused");
      break;
    }
  }
  rate(st);
}
/// One fix, after the kTicksPerFix predictions that lead up to it (not timed).
template <typename S, typename Rse = ResilientEstimator<S, 4>> void BM_RseGpsUpdate(benchmark::State& st) {
  auto r = rse<S, Rse>();
  const RotorSpeeds<S, 4> w = hoverW<S>();
  const Vector3<S> p(0, 0, -5), v = Vector3<S>::Zero();
  std::int64_t t = 0;
  for (auto _ : st) {
    bool ok = true;
    for (int k = 0; k < kTicksPerFix; ++k) ok = ok && accepted(r.predict(t += 4000, w));
    Status s;
    st.SetIterationTime(timed([&] { return r.updatePositionVelocity(t, p, v); }, s));
    if (!ok || !accepted(s)) {
      st.SkipWithError("a prediction or a fix was refused");
      break;
    }
  }
  rate(st);
}
/// One heading, in the aided hover (its predictions and fixes not timed).
template <typename S> void BM_RseCompassUpdate(benchmark::State& st) {
  auto r = rse<S>();
  const RotorSpeeds<S, 4> w = hoverW<S>();
  std::int64_t t = 0;
  int tick = 0;
  for (auto _ : st) {
    if (!aidedTick<S>(st, r, t, tick)) break;
    Status s;
    if (!accepted(r.predict(t, w))) {
      st.SkipWithError("a prediction was refused");
      break;
    }
    st.SetIterationTime(timed([&] { return r.updateHeading(t, S(0)); }, s));
    if (!accepted(s)) {
      st.SkipWithError("a heading was refused");
      break;
    }
  }
  rate(st);
}

/// Per IMU sample: the residual against the prepared prediction (with the attitude channel),
/// CUSUM and window.
template <typename S> void BM_ResidualDetectorWindow(benchmark::State& st) {
  auto r = rse<S>();
  r.predict(4000, hoverW<S>());
  ResidualGenerator<S> g{ResidualScale<S>{}};
  g.prepare(r.imuPrediction());
  WindowedDetector<Cusum<S>, S, 250> d(Cusum<S>{}, S(0.005));
  Vector3<S> gyro(S(0.01), S(0), S(0)), acc(S(0), S(0), -kGravity<S>);
  const Quaternion<S> qs = Quaternion<S>::Identity();
  for (auto _ : st) {
    benchmark::DoNotOptimize(gyro);
    const ImuResidual<S> res = g.compute(gyro, acc, &qs);
    benchmark::DoNotOptimize(d.update(res.score));
  }
  rate(st);
}
/// Per change of the resilient estimate: h_r, its covariance and the factorisations.
template <typename S> void BM_ResidualPrepare(benchmark::State& st) {
  auto r = rse<S>();
  r.predict(4000, hoverW<S>());
  ResidualGenerator<S> g{ResidualScale<S>{}};
  for (auto _ : st) benchmark::DoNotOptimize(g.prepare(r.imuPrediction()));
  rate(st);
}
template <typename S> void BM_Policy(benchmark::State& st) {
  RecoveryPolicy<S> p;
  Estimate<S> e;
  std::int64_t t = 0;
  bool alarm = false;
  for (auto _ : st) {
    t += 4000;
    alarm = (t / 1000000) % 2;
    benchmark::DoNotOptimize(p.update(t, alarm, e));
  }
  rate(st);
}

/// The whole control-rate step: IMU sample (standard prediction, residual, detector), tachometer
/// sample (RSE prediction) and the policy step: what runs every 4 ms between GPS fixes. With
/// ExternalEstimator, the autopilot's estimate is handed over instead and Mars runs no EKF on it.
/// In the aided hover of the estimator benchmarks: a fix and a heading every kTicksPerFix ticks,
/// not timed (BM_RseGpsUpdate times the fix), every status checked.
template <typename S, typename Standard> void marsControlStep(benchmark::State& st) {
  MarsParams<S, 4> p;
  p.resilient.airframe = af<S>();
  p.armDelayS = S(0);
  Mars<S, 4, Cusum<S>, 250, Standard> m(p);
  Estimate<S> e0;
  e0.p = Vector3<S>(0, 0, -5);
  m.initialize(e0);
  const RotorSpeeds<S, 4> w = hoverW<S>();
  const Vector3<S> gyro = Vector3<S>::Zero(), acc(S(0), S(0), -kGravity<S>);
  std::int64_t t = 0;
  int tick = 0;
  for (auto _ : st) {
    t += 4000;
    if (++tick == kTicksPerFix) {
      tick = 0;
      // at the last tick's time stamp, where both estimators' states are
      const FusionStatus a = m.onPositionVelocity(t - 4000, e0.p, e0.v), b = m.onHeading(t - 4000, S(0));
      if (!accepted(a.standard) || !accepted(a.resilient) || !accepted(b.standard) || !accepted(b.resilient)) {
        st.SkipWithError("a fix was refused");
        break;
      }
    }
    Status imu = Status::Ok, tach = Status::Ok;
    const auto t0 = std::chrono::steady_clock::now();
    if constexpr (std::is_same_v<Standard, ExternalEstimator<S>>) {
      e0.timeUs = t;
      m.standard().set(e0);
    }
    imu = m.onImu(t, gyro, acc);
    tach = m.onTachometers(t, w);
    benchmark::DoNotOptimize(m.step(t));
    st.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (!accepted(imu) || !accepted(tach)) {
      st.SkipWithError("an IMU or tachometer sample was refused");
      break;
    }
  }
  rate(st);
}
template <typename S> void BM_MarsControlStep(benchmark::State& st) { marsControlStep<S, StandardEstimator<S>>(st); }
template <typename S> void BM_MarsControlStepExternalEkf(benchmark::State& st) {
  marsControlStep<S, ExternalEstimator<S>>(st);
}

/// The default 21-state filter against its dynamic-size reference (bench::ReferenceDisturbedRse):
/// both predict with the same given wrench input (formed once at hover), the covariance on every
/// prediction; both fuse a fix every kTicksPerFix predictions between the timed calls.
void BM_RseInputPredictEveryStep(benchmark::State& st) {
  auto r = rse<double, ResilientEstimator<double, 4>, 1>();
  const RseInput<double> in = r.inputFrom(hoverW<double>());
  std::int64_t t = 0;
  int tick = 0;
  for (auto _ : st) {
    if (!aidedTick<double>(st, r, t, tick)) break;
    Status s;
    st.SetIterationTime(timed([&] { return r.predict(t, in); }, s));
    if (!accepted(s)) {
      st.SkipWithError("a prediction was refused");
      break;
    }
  }
  rate(st);
}
/// The reference, from the same initial state and covariance as BM_RseInputPredictEveryStep.
bench::ReferenceDisturbedRse disturbedReference(RseInput<double>& in) {
  const auto r = rse<double, ResilientEstimator<double, 4>, 1>();
  RseParams<double, 4> p = r.params();
  in = r.inputFrom(hoverW<double>());
  bench::ReferenceDisturbedRse ref(p);
  const DisturbedNavState<double>& x = r.state();
  Eigen::VectorXd x0(22);
  x0 << x.p, x.v, x.q.w(), x.q.x(), x.q.y(), x.q.z(), x.Omega, x.wind, x.force, x.torque;
  ref.reset(x0, r.covariance());
  return ref;
}
/// The dynamic-size references in the same aided hover (a fix every kTicksPerFix predictions):
/// the 12-state one with its own near-hover input (rotor speeds), the 21-state one with the given
/// wrench input of BM_RseInputPredictEveryStep.
struct PaperReference {
  bench::ReferenceRse r{x500<double>()};
  RotorSpeeds<double, 4> w = hoverW<double>();
  void predict() { r.predict(w, 0.004); }
};
struct DisturbedReference {
  RseInput<double> in;
  bench::ReferenceDisturbedRse r = disturbedReference(in);
  void predict() { r.predict(in, 0.004); }
};
template <typename Ref> void BM_ReferencePredict(benchmark::State& st) {
  Ref ref;
  const Eigen::Vector3d p(0, 0, -5), v(0, 0, 0);
  int tick = 0;
  for (auto _ : st) {
    if (++tick == kTicksPerFix) {
      tick = 0;
      ref.r.updateGps(p, v);
    }
    Status s;
    st.SetIterationTime(timed(
        [&] {
          ref.predict();
          return Status::Ok;
        },
        s));
    benchmark::DoNotOptimize(ref.r.state().data());
  }
  rate(st);
}
template <typename Ref> void BM_ReferenceGpsUpdate(benchmark::State& st) {
  Ref ref;
  const Eigen::Vector3d p(0, 0, -5), v(0, 0, 0);
  for (auto _ : st) {
    for (int k = 0; k < kTicksPerFix; ++k) ref.predict();
    Status s;
    st.SetIterationTime(timed(
        [&] {
          ref.r.updateGps(p, v);
          return Status::Ok;
        },
        s));
    benchmark::DoNotOptimize(ref.r.state().data());
  }
  rate(st);
}

BENCHMARK_TEMPLATE(BM_RotorWrenchNearHover, float);
BENCHMARK_TEMPLATE(BM_RotorWrenchNearHover, double);
BENCHMARK_TEMPLATE(BM_RotorWrenchJacobianDirect, float);
BENCHMARK_TEMPLATE(BM_RotorWrenchJacobianDirect, double);
BENCHMARK_TEMPLATE(BM_RotorWrenchJacobianMap, float);
BENCHMARK_TEMPLATE(BM_RotorWrenchJacobianMap, double);
BENCHMARK_TEMPLATE(BM_RotorWrenchFull, float);
BENCHMARK_TEMPLATE(BM_RotorWrenchFull, double);
BENCHMARK_TEMPLATE(BM_RsePredict, float)->UseManualTime();
BENCHMARK_TEMPLATE(BM_RsePredict, double)->UseManualTime();
BENCHMARK_TEMPLATE(BM_RsePredict, double, PaperResilientEstimator<double, 4>)
    ->Name("BM_PaperRsePredict<double>")
    ->UseManualTime();
// the delayed horizon (AidingParams::fixDelayS 0.1 s, a line of 32 samples): output predictor and
// horizon step per tachometer sample
BENCHMARK_TEMPLATE(BM_RsePredict, float, DelayedResilientEstimator<float, 4>)
    ->Name("BM_DelayedRsePredict<float>")
    ->UseManualTime();
BENCHMARK_TEMPLATE(BM_RsePredict, double, DelayedResilientEstimator<double, 4>)
    ->Name("BM_DelayedRsePredict<double>")
    ->UseManualTime();
// the covariance propagated on every prediction, as the dynamic-size reference does
BENCHMARK_TEMPLATE(BM_RsePredict, double, ResilientEstimator<double, 4>, 1)
    ->Name("BM_RsePredictEveryStep<double>")
    ->UseManualTime();
BENCHMARK_TEMPLATE(BM_RsePredict, double, PaperResilientEstimator<double, 4>, 1)
    ->Name("BM_PaperRsePredictEveryStep<double>")
    ->UseManualTime();
BENCHMARK_TEMPLATE(BM_ReferencePredict, PaperReference)->Name("BM_ReferenceDynamicRsePredict")->UseManualTime();
BENCHMARK(BM_RseInputPredictEveryStep)->Name("BM_RseInputPredictEveryStep<double>")->UseManualTime();
BENCHMARK_TEMPLATE(BM_ReferencePredict, DisturbedReference)
    ->Name("BM_ReferenceDynamicDisturbedRsePredict")
    ->UseManualTime();
BENCHMARK_TEMPLATE(BM_RseGpsUpdate, float)->UseManualTime();
BENCHMARK_TEMPLATE(BM_RseGpsUpdate, double)->UseManualTime();
BENCHMARK_TEMPLATE(BM_RseGpsUpdate, double, PaperResilientEstimator<double, 4>)
    ->Name("BM_PaperRseGpsUpdate<double>")
    ->UseManualTime();
BENCHMARK_TEMPLATE(BM_ReferenceGpsUpdate, PaperReference)->Name("BM_ReferenceDynamicRseGpsUpdate")->UseManualTime();
BENCHMARK_TEMPLATE(BM_ReferenceGpsUpdate, DisturbedReference)
    ->Name("BM_ReferenceDynamicDisturbedRseGpsUpdate")
    ->UseManualTime();
BENCHMARK_TEMPLATE(BM_RseCompassUpdate, float)->UseManualTime();
BENCHMARK_TEMPLATE(BM_RseCompassUpdate, double)->UseManualTime();
BENCHMARK_TEMPLATE(BM_ResidualDetectorWindow, float);
BENCHMARK_TEMPLATE(BM_ResidualDetectorWindow, double);
BENCHMARK_TEMPLATE(BM_ResidualPrepare, float);
BENCHMARK_TEMPLATE(BM_ResidualPrepare, double);
BENCHMARK_TEMPLATE(BM_Policy, float);
BENCHMARK_TEMPLATE(BM_Policy, double);
BENCHMARK_TEMPLATE(BM_MarsControlStep, float)->UseManualTime();
BENCHMARK_TEMPLATE(BM_MarsControlStep, double)->UseManualTime();
BENCHMARK_TEMPLATE(BM_MarsControlStepExternalEkf, float)->UseManualTime();
BENCHMARK_TEMPLATE(BM_MarsControlStepExternalEkf, double)->UseManualTime();
}  // namespace

BENCHMARK_MAIN();
