#include "mars_step.hpp"

#include <new>

#include <mars/mars.hpp>

namespace mars::firmware {

namespace {
#if defined(MARS_FW_EXTERNAL_STANDARD)
// Deployment next to the autopilot's own EKF (ExternalEstimator): Mars runs no IMU-driven EKF.
// The firmware has no EKF2 to read, so a stand-in estimate (last GPS fix, level attitude at the
// compass heading, gyro rate) is handed over every tick, as the autopilot's would be.
using Pipeline = Mars<float, 4, Cusum<float>, 250, ExternalEstimator<float>>;
Estimate<float> external;
#else
using Pipeline = Mars<float, 4>;
#endif
// Static storage, constructed in marsInit: no heap, no static constructors, no guard variables.
alignas(Pipeline) unsigned char storage[sizeof(Pipeline)];
Pipeline* instance() { return reinterpret_cast<Pipeline*>(storage); }
}  // namespace

void marsInit(const float p0[3]) {
  MarsParams<float, 4> p;
  p.resilient.airframe = x500<float>();
  p.armDelayS = 0.5f;  // as mars_record_inputs
  new (storage) Pipeline(p);
  Estimate<float> e;
  e.p = Vector3<float>(p0[0], p0[1], p0[2]);
  instance()->initialize(e);
}

void marsOnImu(const Record& r) {
#if defined(MARS_FW_EXTERNAL_STANDARD)
  external.Omega = Vector3<float>(r.gyro[0], r.gyro[1], r.gyro[2]);
#endif
  instance()->onImu(r.tUs, Vector3<float>(r.gyro[0], r.gyro[1], r.gyro[2]),
                    Vector3<float>(r.accel[0], r.accel[1], r.accel[2]));
}

void marsOnTach(const Record& r) {
  instance()->onTachometers(r.tUs, RotorSpeeds<float, 4>(r.omega[0], r.omega[1], r.omega[2], r.omega[3]));
}

void marsOnGps(const Record& r) {
#if defined(MARS_FW_EXTERNAL_STANDARD)
  external.p = Vector3<float>(r.gpsP[0], r.gpsP[1], r.gpsP[2]);
  external.v = Vector3<float>(r.gpsV[0], r.gpsV[1], r.gpsV[2]);
#endif
  instance()->onPositionVelocity(r.gpsTimeUs, Vector3<float>(r.gpsP[0], r.gpsP[1], r.gpsP[2]),
                                 Vector3<float>(r.gpsV[0], r.gpsV[1], r.gpsV[2]));
}

void marsOnHeading(const Record& r) {
#if defined(MARS_FW_EXTERNAL_STANDARD)
  external.q = quatFromEuler(0.0f, 0.0f, r.heading);
#endif
  instance()->onHeading(r.tUs, r.heading);
}

TickOutput marsStep(std::int64_t tUs) {
#if defined(MARS_FW_EXTERNAL_STANDARD)
  external.timeUs = tUs;
  instance()->standard().set(external);
  if (instance()->standard().resetRequested())
    instance()->standard().clearResetRequest();  // the autopilot resets its EKF
#endif
  const MarsOutput<float> o = instance()->step(tUs);
  TickOutput t;
  t.q[0] = o.estimate.q.w();
  t.q[1] = o.estimate.q.x();
  t.q[2] = o.estimate.q.y();
  t.q[3] = o.estimate.q.z();
  for (int i = 0; i < 3; ++i) {
    t.omega[i] = o.estimate.Omega(i);
    t.p[i] = o.estimate.p(i);
  }
  t.score = o.score;
  t.mode = int(o.policy.mode);
  t.alarm = o.alarm;
  return t;
}

}  // namespace mars::firmware
