#pragma once
/// @file
/// MARS as the simulator's flight computer: mars::Mars fed by the simulated sensors.

#include "mars/pipeline.hpp"
#include "mars/sim/computer.hpp"

namespace mars::sim {

/// Config: the pipeline's parts (MarsConfig), e.g. a resilient estimator with a delay line.
template <int N, typename Point = Cusum<double>, int L = 250, typename Config = MarsConfig<double, N, Point, L>>
class MarsComputer : public FlightComputer<N> {
 public:
  using Pipeline = MarsPipeline<double, N, Config>;
  explicit MarsComputer(const typename Pipeline::Params& p) : mars_(p) {}
  MarsComputer(const typename Pipeline::Params& p, const Point& point) : mars_(p, point) {}

  void start(std::int64_t tUs, const RigidBodyState<double>& x0) override {
    mars_.initialize(estimateOf(tUs, x0));
    out_ = mars_.step(tUs);
  }
  void onImu(const ImuReading& r, bool delivered) override {
    if (delivered) mars_.onImu(r.timeUs, r.gyro, r.accel);
    now_ = r.timeUs;
  }
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, N>& w) override {
    mars_.onTachometers(tUs, w);
    now_ = tUs;
    out_ = mars_.step(tUs);  // one MARS step per control-rate sample
  }
  void onMotorCommands(std::int64_t tUs, const RotorSpeeds<double, N>& cmd) override {
    if (useCommands_) mars_.onMotorCommands(tUs, cmd);
  }
  void onGps(const GpsFix& f) override { mars_.onPositionVelocity(f.timeUs, f.p, f.v); }
  void onCompass(std::int64_t tUs, double psi) override { mars_.onHeading(tUs, psi); }
  void onMagnetometer(std::int64_t tUs, const Vector3<double>& field) override { mars_.onMagneticField(tUs, field); }

  Estimate<double> estimate() const override {
    return out_.policy.source == EstimateSource::Resilient ? mars_.resilient().estimate() : mars_.standard().estimate();
  }
  int rateLoopHz() const override { return out_.policy.rateLoopHz; }
  MissionOverride missionOverride() const override { return out_.policy.mission; }
  double detectorScore() const override { return out_.score; }
  bool alarm() const override { return out_.alarm; }
  int mode() const override { return int(out_.policy.mode); }
  Estimate<double> resilientEstimate() const override { return mars_.resilient().estimate(); }

  const Pipeline& pipeline() const { return mars_; }
  /// Non-const: feed the pipeline a sensor the simulator does not model (onMeasurement).
  Pipeline& pipeline() { return mars_; }
  /// Whether the motor commands reach MARS (its tachometer checks); on by default.
  void useMotorCommands(bool on) { useCommands_ = on; }
  const MarsOutput<double>& lastOutput() const { return out_; }

 private:
  Pipeline mars_;
  MarsOutput<double> out_{};
  std::int64_t now_{0};
  bool useCommands_{true};
};

}  // namespace mars::sim
