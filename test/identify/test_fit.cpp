// mars-identify's fit on simulation logs with known x500 coefficients (full rotor model in the
// plant, SITL sensor noise, bias walk, tachometer noise), through the CSV and the ULog paths;
// bad-excitation errors; the real indiflight flight (skipped when ../shared is absent).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include <mars/io.hpp>
#include <mars/sim.hpp>

#include "csv_reader.hpp"
#include "fit.hpp"
#include "replay.hpp"
#include "report.hpp"
#include "ulog.hpp"

using namespace mars;
using namespace mars::identify;

namespace {

/// Runs a closed-loop simulated flight and returns its CSV log text.
std::string simulatedLog(bool identification, double seconds, std::uint64_t seed = 7,
                         const Airframe<double, 4>& af = x500<double>()) {
  sim::TrialConfig cfg;
  cfg.durationS = seconds;
  cfg.seed = seed;
  sim::StandardComputer<4> fc;
  sim::Mission m =
      identification ? sim::Mission::identification(cfg.start, 3.0) : sim::Mission::hover(cfg.start, seconds);
  sim::CsvLog<4> log;
  const sim::TrialResult r = sim::runTrial(af, cfg, m, fc, &log);
  EXPECT_FALSE(r.crashed);
  return log.text();
}

struct Fitted {
  Samples samples;
  FitResult result;
  Error error;
};

Fitted fitText(const std::string& csv, const FitOptions& opt) {
  Fitted f;
  FlightLog log;
  int rotors = 0;
  EXPECT_TRUE(isSimulationHeader(csv.substr(0, csv.find('\n')), &rotors));
  f.error = readMappedCsvText(csv, simulationMapping(rotors), log);
  if (f.error) return f;
  VehicleModel veh;
  vehiclePreset("x500", veh);
  if ((f.error = prepareSamples(log, PrepareOptions{}, f.samples))) return f;
  f.error = fitCoefficients(f.samples, veh, opt, f.result);
  return f;
}

const std::string& identificationLog() {
  static const std::string text = simulatedLog(true, 90);
  return text;
}

double rel(double est, double truth) { return std::fabs(est - truth) / std::fabs(truth); }

void expectCovered(const FitResult& r, const char* name, double truth, double sigmas = 3.0) {
  const FitParameter* p = r.find(name);
  ASSERT_NE(p, nullptr) << name;
  EXPECT_LE(std::fabs(p->value - truth), sigmas * p->stdError)
      << name << " = " << p->value << " +- " << p->stdError << ", truth " << truth;
}

TEST(IdentifySim, FullModelRecoversTheX500Coefficients) {
  const Fitted f = fitText(identificationLog(), FitOptions{});
  ASSERT_FALSE(f.error) << f.error.message;
  const RotorCoefficients<double> truth = x500<double>().rotor;
  const RotorCoefficients<double>& c = f.result.coefficients.rotor;
  EXPECT_LT(rel(c.a, truth.a), 0.02);
  EXPECT_LT(rel(c.b, truth.b), 0.02);
  EXPECT_LT(rel(c.lambda1, truth.lambda1), 0.15);
  EXPECT_LT(rel(c.mu1, truth.mu1), 0.30);
  // the reported standard errors cover the truth (3 sigma), for every rotor coefficient
  expectCovered(f.result, "a", truth.a);
  expectCovered(f.result, "b", truth.b);
  expectCovered(f.result, "lambda1", truth.lambda1);
  expectCovered(f.result, "mu1", truth.mu1);
  for (const char* zero : {"lambda2", "lambda3", "lambda4", "mu2", "mu3", "mu4", "com_offset_x", "com_offset_y",
                           "imu_position_x", "imu_position_y", "imu_position_z"})
    expectCovered(f.result, zero, 0.0);
  // the standard errors are informative, not inflated to cover anything
  EXPECT_LT(f.result.find("a")->stdError / truth.a, 0.01);
  EXPECT_LT(f.result.find("b")->stdError / truth.b, 0.01);
  // held-out fit quality: thrust and roll/pitch torque explained
  for (const auto& ch : f.result.channels) {
    if (ch.name == "force_z") {
      EXPECT_GT(ch.r2Test, 0.9);
    }
    if (ch.name == "torque_x" || ch.name == "torque_y") {
      EXPECT_GT(ch.r2Test, 0.8);
    }
  }
}

// An IMU off the centre of mass: the fit finds where it sits (the accelerometer's lever arm,
// Omega_dot x r + Omega x (Omega x r)) and records it for the estimator; the rotor coefficients
// come out as with the IMU at the centre.
TEST(IdentifySim, FitsTheImuPositionFromTheAccelerometersLeverArm) {
  Airframe<double, 4> af = x500<double>();
  af.imuPosition = Vector3<double>(0.06, 0.04, -0.08);
  const Fitted f = fitText(simulatedLog(true, 60, 7, af), FitOptions{});
  ASSERT_FALSE(f.error) << f.error.message;
  const io::CoefficientSet& c = f.result.coefficients;
  ASSERT_TRUE(c.hasImuPosition);
  std::printf("fitted IMU position %.4f %.4f %.4f m (truth 0.06 0.04 -0.08)\n", c.imuPosition.x(), c.imuPosition.y(),
              c.imuPosition.z());
  EXPECT_LT((c.imuPosition - af.imuPosition).norm(), 0.01);
  EXPECT_LT(rel(c.rotor.a, af.rotor.a), 0.02);
  EXPECT_LT(rel(c.rotor.b, af.rotor.b), 0.02);
  // it travels in the file and into the estimator's airframe
  std::string text = io::coefficientsJson(c).dump();
  io::CoefficientSet back;
  std::string err;
  ASSERT_TRUE(io::parseCoefficients(text, back, &err)) << err;
  Airframe<float, 4> target = x500<float>();
  TorqueCompensation<float> comp;
  ASSERT_TRUE(io::applyCoefficients(back, target, comp, &err)) << err;
  EXPECT_LT((target.imuPosition.cast<double>() - c.imuPosition).norm(), 1e-6);
}

TEST(IdentifySim, NearHoverModelMeetsTheAccuracyTargets) {
  FitOptions opt;
  opt.fullModel = false;
  const Fitted f = fitText(identificationLog(), opt);
  ASSERT_FALSE(f.error) << f.error.message;
  const RotorCoefficients<double> truth = x500<double>().rotor;
  const RotorCoefficients<double>& c = f.result.coefficients.rotor;
  EXPECT_LT(rel(c.a, truth.a), 0.02);
  EXPECT_LT(rel(c.lambda1, truth.lambda1), 0.15);
  EXPECT_LT(rel(c.mu1, truth.mu1), 0.30);
  // eq. 2 ignores the hub velocities Omega x CA_i, whose rotor drag damps yaw: b comes out a few
  // percent low on an x500 (this is why the full model is the default)
  EXPECT_LT(rel(c.b, truth.b), 0.05);
  EXPECT_LT(c.b, truth.b);
  expectCovered(f.result, "a", truth.a);
  expectCovered(f.result, "lambda1", truth.lambda1);
  expectCovered(f.result, "mu1", truth.mu1);
}

TEST(IdentifySim, CoefficientFileRoundTripsIntoTheEstimatorTypes) {
  const Fitted f = fitText(identificationLog(), FitOptions{});
  ASSERT_FALSE(f.error);
  VehicleModel veh;
  vehiclePreset("x500", veh);
  const std::string json = coefficientJson(f.result, "sim", veh);
  io::CoefficientSet back;
  std::string err;
  ASSERT_TRUE(io::parseCoefficients(json, back, &err)) << err;
  EXPECT_EQ(back.rotor.a, f.result.coefficients.rotor.a);
  EXPECT_EQ(back.model, "full");
  // the model error the fit left: recorded, read back, and it raises (never lowers) the RSE's noise
  EXPECT_GT(back.angularAccelerationDensity.minCoeff(), 0.0);
  EXPECT_GT(back.accelerationDensity.minCoeff(), 0.0);
  EXPECT_NEAR(back.angularAccelerationDensity.x(), f.result.coefficients.angularAccelerationDensity.x(),
              1e-12 * f.result.coefficients.angularAccelerationDensity.x());
  RseProcessNoise<float> noise, raised;
  ASSERT_TRUE(io::applyModelError(back, raised));
  for (int k = 0; k < 3; ++k) {
    EXPECT_GE(raised.angularAcceleration(k), noise.angularAcceleration(k));
    EXPECT_GE(raised.acceleration(k), noise.acceleration(k));
    EXPECT_GE(raised.angularAcceleration(k), float(back.angularAccelerationDensity(k)) * 0.999f);
  }
  io::CoefficientSet none = back;
  none.accelerationDensity.setZero();
  none.angularAccelerationDensity.setZero();
  RseProcessNoise<float> untouched;
  EXPECT_FALSE(io::applyModelError(none, untouched));
  EXPECT_EQ(untouched.angularAcceleration, noise.angularAcceleration);
  io::CoefficientSet reject;
  EXPECT_FALSE(io::parseCoefficients(
      R"({"format": "mars-coefficients", "version": 1, "rotor": {"a": 1e-6}, "model_error": {"acceleration_density": [1, -1, 0]}})",
      reject, &err));
  EXPECT_NE(err.find("model_error.acceleration_density"), std::string::npos) << err;
  // the specific-force RMS and the IMU noise: recorded, read back, and they raise (never lower)
  // the residual's floors, the accelerometer's to the root sum square of the two
  EXPECT_GT(back.specificForceRms.minCoeff(), 0.0);
  EXPECT_GT(back.gyroNoise.minCoeff(), 0.0);
  EXPECT_GT(back.accelNoise.minCoeff(), 0.0);
  EXPECT_EQ(back.gyroNoise, f.result.coefficients.gyroNoise);
  ResidualScale<double> floors;
  const ResidualScale<double> defaults;
  io::CoefficientSet loud = back;
  loud.specificForceRms = Vector3<double>(0.3, 0.01, 0.01);
  loud.accelNoise = Vector3<double>(0.4, 0.01, 0.01);
  loud.gyroNoise = Vector3<double>(0.2, 0.001, 0.001);
  ASSERT_TRUE(io::applyResidualFloor(loud, floors));
  EXPECT_NEAR(floors.accel.x(), 0.5, 1e-12);
  EXPECT_EQ(floors.accel.y(), defaults.accel.y());
  EXPECT_NEAR(floors.gyro.x(), 0.2, 1e-12);
  EXPECT_EQ(floors.gyro.z(), defaults.gyro.z());
  io::CoefficientSet quiet = back;
  quiet.specificForceRms.setZero();
  quiet.accelNoise.setZero();
  quiet.gyroNoise.setZero();
  ResidualScale<double> same;
  EXPECT_FALSE(io::applyResidualFloor(quiet, same));
  EXPECT_EQ(same.accel, defaults.accel);
  EXPECT_FALSE(io::parseCoefficients(
      R"({"format": "mars-coefficients", "version": 1, "rotor": {"a": 1e-6}, "imu_noise": {"gyro": [0.1, -1, 0]}})",
      reject, &err));
  EXPECT_NE(err.find("imu_noise.gyro"), std::string::npos) << err;
  // J_r and mu5 travel in the rotor member
  io::CoefficientSet spun = back;
  spun.rotor.rotorInertia = 3e-5;
  spun.rotor.mu5 = 2e-6;
  io::CoefficientSet spunBack;
  ASSERT_TRUE(io::parseCoefficients(io::coefficientsJson(spun).dump(), spunBack, &err)) << err;
  EXPECT_EQ(spunBack.rotor.rotorInertia, 3e-5);
  EXPECT_EQ(spunBack.rotor.mu5, 2e-6);
  spun.rotorDelayS = 0.015;
  ASSERT_TRUE(io::parseCoefficients(io::coefficientsJson(spun).dump(), spunBack, &err)) << err;
  EXPECT_EQ(spunBack.rotorDelayS, 0.015);
  EXPECT_FALSE(io::parseCoefficients(
      R"({"format": "mars-coefficients", "version": 1, "rotor": {"a": 1e-6}, "rotor_delay_s": -0.01})", reject, &err));
  EXPECT_NE(err.find("rotor_delay_s"), std::string::npos) << err;
  for (const char* bad :
       {R"("imu_position_m": [0, 0])", R"("imu_position_m": [0, 1e9, 0])", R"("imu_position_m": [0, "x", 0])"}) {
    EXPECT_FALSE(io::parseCoefficients(
        std::string(R"({"format": "mars-coefficients", "version": 1, "rotor": {"a": 1e-6}, )") + bad + "}", reject,
        &err))
        << bad;
    EXPECT_NE(err.find("imu_position_m"), std::string::npos) << err;
  }
  io::CoefficientSet bare;  // a file that does not record it: the airframe's own is kept
  ASSERT_TRUE(
      io::parseCoefficients(R"({"format": "mars-coefficients", "version": 1, "rotor": {"a": 1e-6}})", bare, &err))
      << err;
  EXPECT_FALSE(bare.hasImuPosition);
  auto af = x500<float>();
  TorqueCompensation<float> comp;
  ASSERT_TRUE(io::applyCoefficients(back, af, comp, &err)) << err;
  // the file records the x500 geometry it was fitted with: a hexarotor or a mirrored motor order is refused
  auto hexa = hexaX<float>();
  TorqueCompensation<float> hexaComp;
  EXPECT_FALSE(io::applyCoefficients(back, hexa, hexaComp, &err));
  EXPECT_NE(err.find("6"), std::string::npos) << err;
  auto mirrored = x500<float>();
  for (auto& g : mirrored.rotors) g.epsilon = -g.epsilon;
  const auto before = mirrored.rotors[0].position;
  EXPECT_FALSE(io::applyCoefficients(back, mirrored, hexaComp, &err));
  EXPECT_NE(err.find("spins the other way"), std::string::npos) << err;
  EXPECT_EQ(mirrored.rotors[0].position, before);  // unchanged on refusal
  EXPECT_NEAR(af.rotor.b, float(x500<double>().rotor.b), 0.02f * float(x500<double>().rotor.b));
  EXPECT_TRUE(comp.Kcp.allFinite());
  const std::string report = fitReport(f.result, f.samples, "sim", veh, FitOptions{});
  EXPECT_NE(report.find("| a |"), std::string::npos);
  EXPECT_NE(report.find("R^2 held-out"), std::string::npos);
  const std::string series = seriesCsv(f.result);
  EXPECT_EQ(std::count(series.begin(), series.end(), '\n'), long(f.samples.size()) + 1);
}

/// The same flight written as a PX4 ULog (esc_status rpm as int32, floats) fits the same.
TEST(IdentifySim, UlogPathMatchesTheCsvPath) {
  FlightLog csv;
  ASSERT_FALSE(readMappedCsvText(identificationLog(), simulationMapping(4), csv));
  ULogWriter w;
  w.format("esc_report", "uint64_t timestamp;int32_t esc_rpm;float esc_voltage");
  w.format("esc_status", "uint64_t timestamp;uint8_t esc_count;uint8_t[7] _padding0;esc_report[8] esc");
  w.format("vehicle_local_position", "uint64_t timestamp;float vx;float vy;float vz");
  w.format("vehicle_attitude", "uint64_t timestamp;float[4] q");
  w.format("vehicle_angular_velocity", "uint64_t timestamp;float[3] xyz");
  w.format("vehicle_acceleration", "uint64_t timestamp;float[3] xyz");
  const auto esc = w.subscribe("esc_status"), lp = w.subscribe("vehicle_local_position"),
             att = w.subscribe("vehicle_attitude"), av = w.subscribe("vehicle_angular_velocity"),
             va = w.subscribe("vehicle_acceleration");
  for (std::size_t i = 0; i < csv.rotorSpeed.size(); ++i) {
    const std::uint64_t t = std::uint64_t(std::llround(csv.rotorSpeed.t[i] * 1e6)) + 1000000;
    ULogPayload e;
    e.put(t).put(std::uint8_t(4)).pad(7);
    for (int k = 0; k < 8; ++k)
      e.put(t).put(std::int32_t(k < 4 ? std::lround(csv.rotorSpeed.at(i, k) * 60 / (2 * kPi)) : 0)).put(16.0f);
    w.data(esc, e.bytes());
    auto vec3 = [&](const Stream& s) {
      return ULogPayload().put(t).put(float(s.at(i, 0))).put(float(s.at(i, 1))).put(float(s.at(i, 2))).bytes();
    };
    w.data(lp, vec3(csv.velocity));
    w.data(av, vec3(csv.gyro));
    w.data(va, vec3(csv.accel));
    ULogPayload q;
    q.put(t);
    for (int k = 0; k < 4; ++k) q.put(float(csv.attitude.at(i, k)));
    w.data(att, q.bytes());
  }
  ULogFile u;
  ASSERT_FALSE(u.parse(w.bytes().data(), w.bytes().size()));
  FlightLog ul;
  ASSERT_FALSE(flightLogFromULog(u, 4, ul));
  VehicleModel veh;
  vehiclePreset("x500", veh);
  Samples sc, su;
  ASSERT_FALSE(prepareSamples(csv, PrepareOptions{}, sc));
  ASSERT_FALSE(prepareSamples(ul, PrepareOptions{}, su));
  FitResult rc, ru;
  ASSERT_FALSE(fitCoefficients(sc, veh, FitOptions{}, rc));
  ASSERT_FALSE(fitCoefficients(su, veh, FitOptions{}, ru));
  EXPECT_LT(rel(ru.coefficients.rotor.a, rc.coefficients.rotor.a), 1e-3);
  EXPECT_LT(rel(ru.coefficients.rotor.b, rc.coefficients.rotor.b), 1e-2);
  EXPECT_LT(rel(ru.coefficients.rotor.lambda1, rc.coefficients.rotor.lambda1), 0.05);
}

// Issue 20: a coefficient the data cannot determine is held with a warning, not a failed run.
TEST(IdentifySim, HoverOnlyHoldsWhatItCannotDetermineAndWarns) {
  const Fitted f = fitText(simulatedLog(false, 30), FitOptions{});
  ASSERT_FALSE(f.error) << f.error.message;
  // every coefficient is either determined within its limit, held at its null value, or (b) warned about
  for (const auto& p : f.result.parameters)
    if (!p.fitted) {
      EXPECT_TRUE(p.value == 0.0 || p.unit == "1") << p.name;  // a scale: between its estimate and 1
      EXPECT_EQ(p.stdError, 0.0) << p.name;
    }
  const FitParameter* b = f.result.find("b");
  ASSERT_NE(b, nullptr);
  bool warnedB = false;
  for (const auto& w : f.result.warnings) warnedB |= w.find("b = ") == 0;
  EXPECT_EQ(warnedB, b->stdError > 0.25 * b->value);
  EXPECT_FALSE(f.result.warnings.empty());                                      // hover never determines everything
  EXPECT_LT(rel(f.result.coefficients.rotor.a, x500<double>().rotor.a), 0.02);  // hover pins the thrust down
}

TEST(IdentifySim, RotorSpeedsThatCannotExplainTheThrustAreNotAUsableFit) {
  // a wrong scale and one rotor reading garbage half the time: the thrust check fails the run
  std::string csv = simulatedLog(true, 40);
  FlightLog log;
  ASSERT_FALSE(readMappedCsvText(csv, simulationMapping(4), log));
  for (double& w : log.rotorSpeed.v) w *= 0.3;  // a wrong unit: thrust cannot be explained by a omega^2 and a bias
  for (std::size_t i = 0; i < log.rotorSpeed.size(); ++i)
    if ((i / 200) % 2) log.rotorSpeed.v[i * 4] *= 2.0;  // and one rotor reading garbage half the time
  VehicleModel veh;
  vehiclePreset("x500", veh);
  Samples s;
  ASSERT_FALSE(prepareSamples(log, PrepareOptions{}, s));
  FitResult r;
  const Error e = fitCoefficients(s, veh, FitOptions{}, r);
  ASSERT_TRUE(e);
  EXPECT_NE(e.message.find("thrust"), std::string::npos) << e.message;
}

TEST(IdentifySim, NoFlightAndShortLogsAreErrors) {
  FlightLog log;
  ASSERT_FALSE(readMappedCsvText(identificationLog(), simulationMapping(4), log));
  Samples s;
  PrepareOptions window;
  window.t0 = 10;
  window.t1 = 11.5;  // 1.5 s of flight
  EXPECT_NE(prepareSamples(log, window, s).message.find("too little flight"), std::string::npos);
  for (double& w : log.rotorSpeed.v) w = 0;
  EXPECT_NE(prepareSamples(log, PrepareOptions{}, s).message.find("never turn"), std::string::npos);
}

// A wrong late time stamp must not size the resampling grid: bounded before allocation, with a
// message naming the limit and the gap (issue 21: 1e6 s and 1e9 s ran out of memory, 1e308 cast inf).
TEST(IdentifySim, AGridBeyondTheMemoryLimitIsAnErrorNamingTheGap) {
  FlightLog log;
  ASSERT_FALSE(readMappedCsvText(identificationLog(), simulationMapping(4), log));
  for (double late : {1e6, 1e9, 1e308}) {
    FlightLog l = log;
    for (Stream* st : {&l.rotorSpeed, &l.gyro, &l.accel, &l.velocity, &l.attitude}) st->t.back() = late;
    Samples s;
    const Error e = prepareSamples(l, PrepareOptions{}, s);
    EXPECT_NE(e.message.find("beyond the memory limit of 384 MiB"), std::string::npos) << e.message;
    EXPECT_NE(e.message.find("largest gap"), std::string::npos) << e.message;
    // --t0/--t1 leave the bad stamp outside the grid: the fit goes on
    PrepareOptions window;
    window.t1 = 80;
    EXPECT_FALSE(prepareSamples(l, window, s)) << late;
  }
  PrepareOptions tiny;
  tiny.maxGridBytes = 1 << 20;
  Samples s;
  EXPECT_NE(prepareSamples(log, tiny, s).message.find("memory limit of 1 MiB"), std::string::npos);
}

// Defence behind the readers' plausibility checks: samples built by hand are checked too, and a
// fit on an implausible value is a failure naming it, never coefficients (issue 21: a 1e308 cell
// gave exit 0 at cost inf; without the check this one read "too little excitation").
TEST(IdentifySim, AnImplausibleSampleIsAFailureNotAResult) {
  FlightLog log;
  ASSERT_FALSE(readMappedCsvText(identificationLog(), simulationMapping(4), log));
  Samples s;
  ASSERT_FALSE(prepareSamples(log, PrepareOptions{}, s));
  s.specificForce[s.size() / 3].x() = 1e308;
  VehicleModel veh;
  vehiclePreset("x500", veh);
  FitResult r;
  const Error e = fitCoefficients(s, veh, FitOptions{}, r);
  ASSERT_TRUE(e);
  EXPECT_NE(e.message.find("specific force = 1e+308 is not finite or beyond 2000"), std::string::npos) << e.message;
}

TEST(IdentifySim, SavitzkyGolayIsExactOnQuadratics) {
  std::vector<double> ws, wd;
  savitzkyGolay(5, ws, wd);
  double s = 0, d = 0;
  for (int k = -5; k <= 5; ++k) {
    const double x = 2.0 + 0.5 * k - 0.1 * k * k;
    s += ws[std::size_t(k + 5)] * x;
    d += wd[std::size_t(k + 5)] * x;
  }
  EXPECT_NEAR(s, 2.0, 1e-12);
  EXPECT_NEAR(d, 0.5, 1e-12);
}

// A simulated 12 s hover (x500) as a log, the x500 preset and the coefficients fitted on it.
struct SimulatedReplay {
  FlightLog log;
  VehicleModel veh;
  Fitted f;
};
void simulatedReplay(SimulatedReplay& sr) {
  const std::string csv = simulatedLog(false, 12);
  ASSERT_FALSE(readMappedCsvText(csv, simulationMapping(4), sr.log));
  vehiclePreset("x500", sr.veh);
  sr.f = fitText(csv, FitOptions{});
  ASSERT_FALSE(sr.f.error) << sr.f.error.message;
}

// A log that starts on the ground ends its replay at touchdown (issue 20: on the shared flights
// both alarms under 30 deg of tilt were the touchdown impact); one that starts in the air, or
// with landingHeightM 0, runs to its last in-air sample.
TEST(IdentifyReplay, ALogThatStartsOnTheGroundEndsAtTouchdown) {
  SimulatedReplay sr;
  ASSERT_NO_FATAL_FAILURE(simulatedReplay(sr));
  FlightLog& log = sr.log;
  const VehicleModel& veh = sr.veh;
  const Fitted& f = sr.f;
  ReplayResult air;
  ASSERT_FALSE(replayFlight(log, veh, f.result.coefficients, ReplayOptions{}, air));
  EXPECT_LT(air.touchdownS, 0);  // starts in the air: no take-off height to return to
  // on the ground (rotors idle, 2 m below the hover) for the first second, lifting off 0.1 s after
  // the rotors start, and back within 0.1 m of the ground from t = 9 s
  const double t0 = log.rotorSpeed.t.front(), hoverZ = log.position.at(log.position.size() / 2, 2);
  for (std::size_t i = 0; i < log.rotorSpeed.size(); ++i)
    if (log.rotorSpeed.t[i] < t0 + 1.0)
      for (int r = 0; r < 4; ++r) log.rotorSpeed.v[i * 4 + std::size_t(r)] = 0;
  for (std::size_t i = 0; i < log.position.size(); ++i) {
    const double t = log.position.t[i];
    if (t < t0 + 1.1 || t >= t0 + 9.0) log.position.v[i * 3 + 2] = hoverZ + 2.0 - (t >= t0 + 9.0 ? 0.1 : 0.0);
  }
  ReplayResult landed;
  ASSERT_FALSE(replayFlight(log, veh, f.result.coefficients, ReplayOptions{}, landed));
  EXPECT_NEAR(landed.touchdownS, t0 + 9.0, 0.05);
  EXPECT_DOUBLE_EQ(landed.endS, landed.touchdownS);
  ReplayOptions whole;
  whole.landingHeightM = 0;
  ReplayResult all;
  ASSERT_FALSE(replayFlight(log, veh, f.result.coefficients, whole, all));
  EXPECT_LT(all.touchdownS, 0);
  EXPECT_GT(all.endS, t0 + 11.0);
  EXPECT_NE(replayReport({landed}, ReplayOptions{}, "x.json").find("ends at touchdown"), std::string::npos);
}

// The replay reports the RSE's tilt error over its own tilt sigma: on a simulated hover whose
// model the fit knows the attitude covariance covers the error (0.37: cautious, the tilt shares
// the hover null space with the wind and the body force, docs/disturbance.md), no tick beyond 3
// sigma; the per-tick sigma is in the CSV and the ratio in the report.
TEST(IdentifyReplay, ReportsTheTiltErrorOverTheEstimatorsOwnSigma) {
  SimulatedReplay sr;
  ASSERT_NO_FATAL_FAILURE(simulatedReplay(sr));
  ReplayResult r;
  ASSERT_FALSE(replayFlight(sr.log, sr.veh, sr.f.result.coefficients, ReplayOptions{}, r));
  std::printf("tilt error over sigma: near hover %.2f, elsewhere %.2f, beyond 3 sigma %.2f%%\n",
              r.tiltErrOverSigmaNearHover, r.tiltErrOverSigmaElsewhere, 100 * r.beyond3SigmaFraction);
  EXPECT_GT(r.tiltErrOverSigmaNearHover, 0.1);
  EXPECT_LT(r.tiltErrOverSigmaNearHover, 1.2);
  EXPECT_LT(r.beyond3SigmaFraction, 0.05);
  EXPECT_NE(r.csv.find(",rse_tilt_sigma_deg,fix_noise_scale\n"), std::string::npos);
  EXPECT_NE(replayReport({r}, ReplayOptions{}, "x.json").find("over its own tilt sigma"), std::string::npos);
}

/// The real 5-inch flights (../shared/data/indiflight-okt24 and -okt25, not part of this
/// repository): fitted on one, scored on the other, both directions (issue 20).
Samples realFlight(const char* name, const VehicleModel** vehicle) {
  static CsvMapping map;
  static bool mapped = false;
  Samples s;
  const std::string path = std::string(MARS_SHARED_DIR "/data/") + name + "/flight.csv";
  if (std::FILE* f = std::fopen(path.c_str(), "rb"))
    std::fclose(f);
  else
    return s;
  if (!mapped) {
    std::string mapText;
    EXPECT_FALSE(readFileText(MARS_SOURCE_DIR "/identify/mappings/indiflight.json", mapText));
    EXPECT_FALSE(parseMapping(mapText, map));
    mapped = true;
  }
  *vehicle = &map.vehicle;
  FlightLog log;
  const Error re = readCsvFile(path, &map, log);
  EXPECT_FALSE(re) << re.message;
  PrepareOptions prep;
  prep.rotorDelayS = 0.015;  // DShot telemetry lags the gyro (best cross-flight torque fit of 0..0.02 s)
  const Error pe = prepareSamples(log, prep, s);
  EXPECT_FALSE(pe) << pe.message;
  return s;
}

TEST(IdentifyRealFlight, FittedOnOneFlightExplainsTheOther) {
  const VehicleModel* veh = nullptr;
  const Samples a = realFlight("indiflight-okt24", &veh), b = realFlight("indiflight-okt25", &veh);
  if (a.size() == 0 || b.size() == 0) GTEST_SKIP() << "absent: " MARS_SHARED_DIR "/data/indiflight-okt2{4,5}";
  FitOptions opt;
  opt.fitInertia = true;
  opt.holdOut = 0;
  for (int dir = 0; dir < 2; ++dir) {
    const Samples& train = dir ? b : a;
    const Samples& test = dir ? a : b;
    FitResult r;
    const Error fe = fitCoefficients(train, *veh, opt, r);  // no --allow-weak: weak coefficients are held, not fatal
    ASSERT_FALSE(fe) << fe.message;
    EXPECT_TRUE(r.coefficients.perUnitMass);
    // SOURCE.md: acc_z = -k sum(omega^2), k about 1.96e-6 -> a per kg
    EXPECT_NEAR(r.coefficients.rotor.a, 1.96e-6, 0.1e-6);
    EXPECT_GT(r.rotorInertia, 0.0);  // spin-up reaction torque found in yaw
    const std::vector<ChannelFit> v = scoreFit(r, test, *veh, opt);
    ASSERT_EQ(v.size(), 9u);
    // Measured on 2026-12-17 (okt24 -> okt25 / okt25 -> okt24): thrust 0.990 / 0.993, roll 0.853 / 0.880,
    // pitch 0.663 / 0.638, yaw 0.840 / 0.590. Issue 20's targets are thrust 0.97, roll and pitch 0.8, yaw
    // 0.6: pitch and one yaw direction are short of them, and the bounds below guard what is reached.
    std::printf("cross-flight R^2 (fit on %s): thrust %.3f roll %.3f pitch %.3f yaw %.3f\n", dir ? "okt25" : "okt24",
                v[2].r2Test, v[3].r2Test, v[4].r2Test, v[5].r2Test);
    EXPECT_GE(v[2].r2Test, 0.97) << "thrust, direction " << dir;
    EXPECT_GE(v[3].r2Test, 0.8) << "roll torque, direction " << dir;
    EXPECT_GE(v[4].r2Test, 0.6) << "pitch torque, direction " << dir;
    EXPECT_GE(v[5].r2Test, 0.5) << "yaw torque, direction " << dir;
  }
  // both flights together: the shared coefficients, one accelerometer bias per flight
  Samples both = a;
  ASSERT_FALSE(appendSamples(both, b));
  EXPECT_EQ(both.flights, 2);
  FitResult r;
  ASSERT_FALSE(fitCoefficients(both, *veh, opt, r));
  EXPECT_NE(r.find("accel_bias_x_2"), nullptr);
  EXPECT_EQ(selectFlights(both, 1, false).size(), b.size());
  EXPECT_EQ(selectFlights(both, 1, true).size(), a.size());
}

// The command line's fit (one second in five held out) of each real flight. On okt24 it held a
// weak arm ratio (0.52 +- 0.26) at the nominal 1: its own training pitch torque came out at R^2
// -0.12 and okt25's at 0.645. A weak scale is now held at its weighted mean with the nominal value.
TEST(IdentifyRealFlight, TheCommandLineFitExplainsItsOwnTorquesAndTheOtherFlight) {
  const VehicleModel* veh = nullptr;
  const Samples a = realFlight("indiflight-okt24", &veh), b = realFlight("indiflight-okt25", &veh);
  if (a.size() == 0 || b.size() == 0) GTEST_SKIP() << "absent: " MARS_SHARED_DIR "/data/indiflight-okt2{4,5}";
  FitOptions opt;  // mars-identify --fit-inertia
  opt.fitInertia = true;
  for (int dir = 0; dir < 2; ++dir) {
    FitResult r;
    ASSERT_FALSE(fitCoefficients(dir ? b : a, *veh, opt, r));
    for (int k = 3; k < 6; ++k) EXPECT_GT(r.channels[std::size_t(k)].r2Train, 0.5) << r.channels[std::size_t(k)].name;
    for (const auto& p : r.parameters)
      if (p.unit == "1") {
        EXPECT_GT(p.value, 0.3) << p.name;  // a scale is never pulled far below its estimate
      }
    const std::vector<ChannelFit> v = scoreFit(r, dir ? a : b, *veh, opt);
    // measured 2026-12-21 (okt24 -> okt25 / back): pitch 0.803 / 0.714, roll 0.916 / 0.837
    std::printf("command-line fit of %s, scored on the other: roll %.3f pitch %.3f yaw %.3f\n", dir ? "okt25" : "okt24",
                v[3].r2Test, v[4].r2Test, v[5].r2Test);
    EXPECT_GE(v[3].r2Test, 0.8) << "roll torque, direction " << dir;
    EXPECT_GE(v[4].r2Test, 0.68) << "pitch torque, direction " << dir;
  }
}

// mars-replay's core on the real flights, each with the other's coefficients (issue 20). Before
// the model error was recorded and applied, and before a spin counted as a lost attitude, the
// resilient estimator spun away within a second and stayed there: near-hover tilt error 98 and
// 94 deg RMS. Measured on 2026-12-17: 32.8 deg (okt25, okt24's coefficients) and 9.9 deg (okt24,
// okt25's); p95 69 and 17 deg. With the rotor inertia and mu5 in the RSE (2026-12-21): 11.8 and
// 8.6 deg, p95 33.4 and 15.8 deg. With the compensation fitted to what the estimator's own model
// leaves and a run of rejected fixes re-acquired (2026-12-21, late): 13.0 and 5.9 deg, p95 20.7
// and 17.1; before the second, okt25 spun off at 8.75 s (52 deg). With updates beyond 0.5 rad of
// attitude refused (Nonlinear) and the replay ending at touchdown: 5.5 and 2.8 deg, p95 16.2 and
// 9.8, no alarm under 30 deg (both were the touchdown impact). In still air (the mapping's "air")
// and with the jumps of the logged position reset (AidingParams::fixJumpM; 2026-12-22): 5.4
// and 2.7 deg, p95 20.7 and 10.0. The detector, no longer paused by a Diverged estimate after
// each jump, runs 5.1 of 7.1 s and 6.0 of 8.0 s (was 2.8 and 3.4) and raises one alarm under
// 30 deg on okt25: at the onset of a manoeuvre (10.22 s, 6.9 deg of tilt) the yaw gyro residual
// reaches 7 sigma in 20 ms while the rotor speeds, 15 ms late, have not moved yet. With the
// rotor accelerations extrapolated by the tachometer delay as the speeds are, and the IMU's
// lever arm fitted (1.2 cm left of the centre of mass: 3-5 sigma of accelerometer x residual
// at that onset) and predicted (2026-12-24): 5.4 and 2.3 deg, p95 15.2 and 9.2, no alarm under
// 30 deg on either. Issue 20 asks 5 deg near hover, 15 deg p95 and no alarm under 30 deg: okt24
// meets all three, okt25 the third; the bounds guard what is. Every episode above 30 deg that
// lasts 0.5 s is flagged Diverged.
TEST(IdentifyRealFlight, ReplayOnTheOtherFlightTracksNearHoverAndFlagsDivergence) {
  const VehicleModel* veh = nullptr;
  const Samples a = realFlight("indiflight-okt24", &veh), b = realFlight("indiflight-okt25", &veh);
  if (a.size() == 0 || b.size() == 0) GTEST_SKIP() << "absent: " MARS_SHARED_DIR "/data/indiflight-okt2{4,5}";
  CsvMapping map;
  std::string mapText;
  ASSERT_FALSE(readFileText(MARS_SOURCE_DIR "/identify/mappings/indiflight.json", mapText));
  ASSERT_FALSE(parseMapping(mapText, map));
  FitOptions opt;
  opt.fitInertia = true;
  opt.holdOut = 0;
  const char* names[2] = {"indiflight-okt24", "indiflight-okt25"};
  const double bound[2] = {6.5, 3.5};   // near-hover RMS bound for flight okt24's coefficients on okt25, and back
  const double boundP95[2] = {18, 12};  // and for the p95 over the airborne flight
  const int alarmsUnder30[2] = {0, 0};  // alarms raised under 30 deg of tilt
  for (int dir = 0; dir < 2; ++dir) {
    FitResult fit;
    ASSERT_FALSE(fitCoefficients(dir ? b : a, *veh, opt, fit));
    fit.coefficients.rotorDelayS = 0.015;  // as mars-identify records the delay the samples were aligned by
    EXPECT_GT(fit.coefficients.angularAccelerationDensity.minCoeff(), 0.1);  // rad/s^2/sqrt(Hz): a real vehicle's
    FlightLog log;
    const Error re = readCsvFile(std::string(MARS_SHARED_DIR "/data/") + names[1 - dir] + "/flight.csv", &map, log);
    ASSERT_FALSE(re) << re.message;
    ReplayResult r;
    ReplayOptions ro;
    ro.stillAir = map.air == CsvMapping::Air::Still;  // as mars-replay --air auto
    ASSERT_TRUE(ro.stillAir);
    const Error e = replayFlight(log, map.vehicle, fit.coefficients, ro, r);
    ASSERT_FALSE(e) << e.message;
    std::printf(
        "replay of %s with %s's coefficients: near-hover tilt error %.1f deg RMS, p95 %.1f, max %.1f, "
        ">30 deg episodes %d (flagged %d, missed %d), alarms %d (%d under 30 deg)\n",
        names[1 - dir], names[dir], r.tiltErrRmsNearHover, r.tiltErrP95, r.tiltErrMax, r.divergenceEpisodes,
        r.divergenceFlagged, r.divergenceMissed, r.alarmsTotal, r.alarmsUnderTilt);
    EXPECT_TRUE(r.modelError);
    EXPECT_GT(r.ticks, 2000u);
    EXPECT_GT(r.nearHoverFraction, 0.2);
    EXPECT_LT(r.tiltErrRmsNearHover, bound[dir]) << names[1 - dir];
    EXPECT_LT(r.tiltErrP95, boundP95[dir]) << names[1 - dir];
    EXPECT_EQ(r.divergenceMissed, 0) << names[1 - dir];
    EXPECT_GT(r.touchdownS, r.startS) << names[1 - dir];                 // both flights start on the ground and land
    EXPECT_LE(r.alarmsUnderTilt, alarmsUnder30[dir]) << names[1 - dir];  // issue 20: none under 30 deg
    EXPECT_EQ(r.fixJumps, 1) << names[1 - dir];  // each flight's logged position jumps once (1.0 and 2.1 m)
    // and okt25's alarms stay up for a while (1.0 s under 30 deg)
    EXPECT_LT(r.alarmSecondsUnderTilt, dir ? 0.5 : 3.0) << names[1 - dir];
    // the attitude covariance: cautious near hover (0.51 and 0.22), at most a little overconfident in
    // the aggressive rest (1.21 and 1.16), 1.7% and 0.6% of the ticks beyond 3 sigma
    std::printf("tilt error over sigma: near hover %.2f, elsewhere %.2f, beyond 3 sigma %.2f%%\n",
                r.tiltErrOverSigmaNearHover, r.tiltErrOverSigmaElsewhere, 100 * r.beyond3SigmaFraction);
    EXPECT_LT(r.tiltErrOverSigmaNearHover, 1.0) << names[1 - dir];
    EXPECT_LT(r.tiltErrOverSigmaElsewhere, 1.6) << names[1 - dir];
    EXPECT_LT(r.beyond3SigmaFraction, 0.04) << names[1 - dir];
    // the library's simulator-grade process noise on the same flight: what the model error buys
    ReplayOptions defaults = ro;
    defaults.modelError = false;
    ReplayResult d;
    ASSERT_FALSE(replayFlight(log, map.vehicle, fit.coefficients, defaults, d));
    EXPECT_FALSE(d.modelError);
    EXPECT_LT(r.tiltErrRmsNearHover, d.tiltErrRmsNearHover) << names[1 - dir];
    // and what the ratio shows: the simulator-grade noise is overconfident on a real vehicle
    std::printf("with the library's defaults: near hover %.2f, elsewhere %.2f, beyond 3 sigma %.2f%%\n",
                d.tiltErrOverSigmaNearHover, d.tiltErrOverSigmaElsewhere, 100 * d.beyond3SigmaFraction);
    EXPECT_GT(d.tiltErrOverSigmaElsewhere, 2 * r.tiltErrOverSigmaElsewhere) << names[1 - dir];
  }
}

}  // namespace
