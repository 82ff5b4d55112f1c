#pragma once
// Runs the resilient estimator (Scalar = float or double) beside a simulated flight.
#include <mars/mars.hpp>

#include "../support/sim_flight.hpp"

namespace mars::test {

template <typename S> RseParams<S, 4> x500RseParams() {
  RseParams<S, 4> p;
  p.airframe = x500<S>();
  return p;
}

/// Errors of one run, accumulated after a burn-in.
struct RseRunStats {
  double rollPitchSq = 0, rateSq = 0;
  long samples = 0;
  double rollPitchRmse() const { return std::sqrt(rollPitchSq / (2.0 * samples)); }
  double rateRmse() const { return std::sqrt(rateSq / (3.0 * samples)); }
};

template <typename S, typename Estimator = ResilientEstimator<S, 4>> struct RseRun {
  SimFlight flight;
  Estimator rse;
  bool strict = true;  ///< every call must return Ok (else they are counted in refused)
  int refused = 0;

  RseRun(unsigned seed, const RseParams<S, 4>& params = x500RseParams<S>()) : flight(seed), rse(params) {}
  /// The flight of params.airframe (the truth's airframe, in double), with yaw steps every yawStepS.
  RseRun(unsigned seed, const Airframe<double, 4>& truth, const RseParams<S, 4>& params, double yawStepS,
         const sim::SensorProfile& sensors = sim::SensorProfile::sitl())
      : flight(seed, truth, yawStepS, sensors), rse(params) {}

  /// Initialises from the truth, rotated by an attitude error (rad, body rotation vector).
  Status start(const Vector3<double>& attitudeError = Vector3<double>::Zero(), double attSigma = 0.05) {
    const auto& x = flight.truth();
    typename Estimator::State s;
    s.p = x.p.cast<S>();
    s.v = x.v.cast<S>();
    s.q = (x.q * quatExp(attitudeError)).normalized().template cast<S>();
    s.Omega = x.Omega.cast<S>();
    InitSigmas<S> sig;
    sig.attitude = S(attSigma);
    return rse.initialize(flight.timeUs(), s, rse.covarianceFrom(sig));
  }

  /// One control tick: flight, tachometer step, then GPS and compass when due.
  /// Returns whether GPS was fused; *nis receives the GPS NIS.
  bool step(double* nis = nullptr) {
    const bool gps = flight.tick();
    const std::int64_t t = flight.timeUs();
    const Status s = rse.predict(t, flight.tachometers().cast<S>());
    if (strict) {
      EXPECT_EQ(s, Status::Ok);
    }
    refused += s != Status::Ok;
    if (gps) {
      Innovation<S, 6> info;
      const Status f =
          rse.updatePositionVelocity(t, flight.gpsPosition().cast<S>(), flight.gpsVelocity().cast<S>(), &info);
      if (nis) *nis = double(info.nis);
      const Status h = rse.updateHeading(t, S(flight.compass()));
      if (strict) {
        EXPECT_EQ(f, Status::Ok);
        EXPECT_EQ(h, Status::Ok);
      }
      refused += (f != Status::Ok) + (h != Status::Ok);
    }
    return gps;
  }

  /// Attitude error (body rotation vector from estimate to truth) and rate error.
  Vector3<double> attitudeError() const {
    const Quaternion<double> qe = rse.state().q.template cast<double>();
    return quatLog(Quaternion<double>(qe.conjugate() * flight.truth().q));
  }
  Vector3<double> rateError() const { return flight.truth().Omega - rse.state().Omega.template cast<double>(); }
};

}  // namespace mars::test
