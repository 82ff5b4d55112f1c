// Readers of mars-identify: JSON, coefficient files, ULog (writer round trip and every kind of
// malformed file), mapped CSV (units, frames, bad rows).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>

#include <mars/io.hpp>

#include "csv_reader.hpp"
#include "ulog.hpp"

using namespace mars;
using namespace mars::identify;

namespace {

bool contains(const std::string& s, const char* what) { return s.find(what) != std::string::npos; }

// --- JSON -------------------------------------------------------------------------------------

TEST(Json, ParsesAndRoundTrips) {
  io::Json v;
  std::string err;
  ASSERT_TRUE(io::parseJson(R"({"a": [1, -2.5e-3, true, null], "s": "x\"\n", "o": {}})", v, &err)) << err;
  ASSERT_TRUE(v.is_object());
  EXPECT_DOUBLE_EQ(v["a"][1].get<double>(), -2.5e-3);
  EXPECT_EQ(v["s"].get<std::string>(), "x\"\n");
  const std::string out = io::dumpJson(v);
  io::Json w;
  ASSERT_TRUE(io::parseJson(out, w));
  EXPECT_EQ(out, io::dumpJson(w));
}

TEST(Json, ErrorsNameWhereAndWhat) {
  io::Json v;
  std::string e;
  EXPECT_FALSE(io::parseJson("{\n  \"a\": 1,\n  \"b\": tru\n}", v, &e));
  EXPECT_TRUE(contains(e, "line 4, column 0")) << e;  // where the literal ends
  EXPECT_TRUE(contains(e, "byte")) << e;
  EXPECT_FALSE(io::parseJson("[1, 2", v, &e));
  EXPECT_FALSE(io::parseJson("{\"a\": 1, \"a\": 2}", v, &e));
  EXPECT_TRUE(contains(e, "duplicate")) << e;
  EXPECT_FALSE(io::parseJson("01", v, &e));
  EXPECT_FALSE(io::parseJson("1e999", v, &e));
  EXPECT_TRUE(contains(e, "overflow")) << e;
  EXPECT_FALSE(io::parseJson(std::string(200, '['), v, &e));
  EXPECT_TRUE(contains(e, "deeper")) << e;
  EXPECT_FALSE(io::parseJson(std::string(100000, '[') + std::string(100000, ']'), v, &e));
  EXPECT_TRUE(contains(e, "deeper")) << e;
  v = 7;
  EXPECT_FALSE(io::parseJson("{\"a\":", v, &e));
  EXPECT_EQ(v, 7);  // untouched on failure
}

// --- coefficient files ------------------------------------------------------------------------

TEST(CoefficientFile, RoundTripsIntoTheAirframe) {
  io::CoefficientSet c;
  c.rotor = x500<double>().rotor;
  c.rotor.lambda3 = 1e-6;
  c.compensation.Kcp(1, 0) = -0.05;
  c.compensation.tauB = Vector3<double>(0.01, -0.02, 0.003);
  c.comOffset = Vector3<double>(-0.01, 0.002, 0);
  c.massKg = 2.0;
  c.inertia = Vector3<double>(0.02, 0.03, 0.04).asDiagonal();
  const std::string text = io::dumpJson(io::coefficientsJson(c));
  io::CoefficientSet back;
  std::string err;
  ASSERT_TRUE(io::parseCoefficients(text, back, &err)) << err;
  EXPECT_EQ(back.rotor.a, c.rotor.a);
  EXPECT_EQ(back.rotor.lambda3, c.rotor.lambda3);
  EXPECT_EQ(back.compensation.Kcp, c.compensation.Kcp);
  auto af = iris<float>();
  io::ApplyOptions opt;
  opt.takeMass = opt.takeInertia = true;
  TorqueCompensation<float> comp;
  ASSERT_TRUE(io::applyCoefficients(back, af, comp, &err, opt)) << err;
  EXPECT_FLOAT_EQ(af.rotor.a, float(c.rotor.a));
  EXPECT_FLOAT_EQ(af.mass, 2.0f);
  EXPECT_FLOAT_EQ(af.inertia(1, 1), 0.03f);
  EXPECT_FLOAT_EQ(comp.Kcp(1, 0), -0.05f);
  // rotor positions now measured from the fitted centre of mass
  EXPECT_FLOAT_EQ(af.rotors[0].position.x(), iris<float>().rotors[0].position.x() + 0.01f);
  EXPECT_FLOAT_EQ(af.rotors[0].position.y(), iris<float>().rotors[0].position.y() - 0.002f);
}

TEST(CoefficientFile, PerUnitMassScalesByTheAirframeMass) {
  io::CoefficientSet c;
  c.perUnitMass = true;
  c.rotor.a = 2e-6;
  c.rotor.b = 3e-8;
  c.compensation.tauB = Vector3<double>(0.1, 0, 0);
  const std::string text = io::dumpJson(io::coefficientsJson(c));
  io::CoefficientSet back;
  ASSERT_TRUE(io::parseCoefficients(text, back));
  auto af = x500<double>();  // 2 kg
  TorqueCompensation<double> comp;
  ASSERT_TRUE(io::applyCoefficients(back, af, comp));
  EXPECT_DOUBLE_EQ(af.rotor.a, 4e-6);
  EXPECT_DOUBLE_EQ(af.rotor.b, 6e-8);
  EXPECT_DOUBLE_EQ(comp.tauB.x(), 0.2);
}

TEST(CoefficientFile, BadFilesAreNamed) {
  io::CoefficientSet c;
  std::string err;
  EXPECT_FALSE(io::parseCoefficients("{}", c, &err));
  EXPECT_TRUE(contains(err, "format"));
  EXPECT_FALSE(io::parseCoefficients(R"({"format":"mars-coefficients","version":2,"rotor":{"a":1}})", c, &err));
  EXPECT_TRUE(contains(err, "version"));
  EXPECT_FALSE(io::parseCoefficients(R"({"format":"mars-coefficients","version":1,"rotor":{"a":0}})", c, &err));
  EXPECT_TRUE(contains(err, "rotor.a"));
  EXPECT_FALSE(io::parseCoefficients(R"({"format":"mars-coefficients","version":1,"rotor":{"a":"x"}})", c, &err));
  EXPECT_FALSE(io::parseCoefficients(R"({"format":"mars-coefficients","version":1,"rotor":{"a":1},
                                         "compensation":{"Kcp":[1,2]}})",
                                     c, &err));
  EXPECT_TRUE(contains(err, "Kcp"));
  EXPECT_FALSE(io::parseCoefficients(R"({"format":"mars-coefficients","version":1,"rotor":{"a":1e999}})", c, &err));
  EXPECT_TRUE(contains(err, "overflow")) << err;
  EXPECT_FALSE(io::parseCoefficients(R"({"format":"mars-coefficients","version":1,"rotor":{"a":1},
                                         "mass_kg":null})",
                                     c, &err));
  EXPECT_TRUE(contains(err, "mass_kg")) << err;
  EXPECT_FALSE(io::readCoefficientFile("/nonexistent/c.json", c, &err));
  EXPECT_TRUE(contains(err, "cannot open"));
}

// --- ULog -------------------------------------------------------------------------------------

/// A small PX4-like log: nested esc_report array with trailing padding, attitude, local position,
/// angular velocity, sensor_combined, two rpm instances, info, parameters, a logged string.
ULogWriter sampleLog(int samples = 20) {
  ULogWriter w(123456);
  w.format("esc_report",
           "uint64_t timestamp;int32_t esc_rpm;float esc_voltage;uint8_t esc_address;uint8_t[3] _padding0");
  w.format("esc_status",
           "uint64_t timestamp;uint16_t counter;uint8_t esc_count;uint8_t[5] _padding0;esc_report[4] esc");
  w.format("vehicle_local_position", "uint64_t timestamp;float x;float y;float z;float vx;float vy;float vz");
  w.format("vehicle_attitude", "uint64_t timestamp;float[4] q;uint8_t quat_reset_counter;uint8_t[3] _padding0");
  w.format("vehicle_angular_velocity", "uint64_t timestamp;float[3] xyz");
  w.format("sensor_combined", "uint64_t timestamp;float[3] gyro_rad;float[3] accelerometer_m_s2");
  w.format("rpm", "uint64_t timestamp;float indicated_frequency_rpm;float estimated_accurancy_rpm");
  w.info("sys_name", "PX4");
  w.info("ver_hw", "MARS_TEST");
  w.parameter("MPC_XY_VEL_MAX", 12.0f);
  w.parameter("SYS_AUTOSTART", std::int32_t(4001));
  const auto esc = w.subscribe("esc_status"), lp = w.subscribe("vehicle_local_position"),
             att = w.subscribe("vehicle_attitude"), av = w.subscribe("vehicle_angular_velocity"),
             sc = w.subscribe("sensor_combined"), r0 = w.subscribe("rpm", 0), r1 = w.subscribe("rpm", 1);
  for (int k = 0; k < samples; ++k) {
    const std::uint64_t t = 1000000 + 4000 * std::uint64_t(k);
    ULogPayload e;
    e.put(t).put(std::uint16_t(k)).put(std::uint8_t(4)).pad(5);
    for (int i = 0; i < 4; ++i) e.put(t).put(std::int32_t(6000 + 100 * i + k)).put(16.2f).put(std::uint8_t(i)).pad(3);
    w.data(esc, e.bytes());
    w.data(lp, ULogPayload().put(t).put(1.0f).put(2.0f).put(-3.0f).put(0.5f * float(k)).put(0.25f).put(-0.1f).bytes());
    const float c = std::cos(0.01f * float(k)), s = std::sin(0.01f * float(k));
    // attitude without its trailing padding, as PX4 writes it
    w.data(att, ULogPayload().put(t).put(c).put(0.0f).put(0.0f).put(s).put(std::uint8_t(0)).bytes());
    w.data(av, ULogPayload().put(t).put(0.1f).put(-0.2f).put(0.02f).bytes());
    w.data(sc, ULogPayload().put(t).put(0.1f).put(-0.2f).put(0.02f).put(0.0f).put(0.0f).put(-9.81f).bytes());
    w.data(r0, ULogPayload().put(t).put(6000.0f).put(10.0f).bytes());
    w.data(r1, ULogPayload().put(t + 100).put(6100.0f).put(10.0f).bytes());
  }
  w.log(6, 1000000, "[commander] Takeoff detected");
  w.dropout(15);
  return w;
}

TEST(ULog, WriterOutputRoundTrips) {
  const ULogWriter w = sampleLog();
  ULogFile u;
  const Error e = u.parse(w.bytes().data(), w.bytes().size());
  ASSERT_FALSE(e) << e.message;
  EXPECT_EQ(u.version(), 1);
  EXPECT_EQ(u.startTimestampUs(), 123456u);
  EXPECT_EQ(u.info().at("sys_name"), "PX4");
  EXPECT_EQ(u.parameters().at("MPC_XY_VEL_MAX"), 12.0);
  EXPECT_EQ(u.parameters().at("SYS_AUTOSTART"), 4001.0);
  ASSERT_EQ(u.logMessages().size(), 1u);
  EXPECT_EQ(u.dropouts(), 1u);
  const ULogSubscription* esc = u.find("esc_status");
  ASSERT_NE(esc, nullptr);
  EXPECT_EQ(esc->samples, 20u);
  const ULogLocator loc = u.locate(*esc->format, "esc[2].esc_rpm");
  ASSERT_TRUE(loc.valid());
  EXPECT_EQ(ULogFile::value(*esc, 5, loc), 6205.0);
  EXPECT_FALSE(u.locate(*esc->format, "esc[4].esc_rpm").valid());
  EXPECT_FALSE(u.locate(*esc->format, "esc").valid());
  ASSERT_NE(u.find("rpm", 1), nullptr);
  EXPECT_EQ(u.find("rpm", 2), nullptr);

  FlightLog log;
  ASSERT_FALSE(flightLogFromULog(u, 4, log));
  ASSERT_EQ(log.rotorSpeed.size(), 20u);
  EXPECT_NEAR(log.rotorSpeed.at(5, 2), 6205.0 * 2 * kPi / 60, 1e-9);
  EXPECT_NEAR(log.velocity.at(4, 0), 2.0, 1e-6);
  EXPECT_NEAR(log.attitude.at(3, 3), std::sin(0.03f), 1e-6);
  EXPECT_NEAR(log.gyro.at(0, 1), -0.2, 1e-6);
  EXPECT_NEAR(log.accel.at(0, 2), -9.81, 1e-5);
  EXPECT_NEAR(log.rotorSpeed.t[1] - log.rotorSpeed.t[0], 0.004, 1e-9);
}

TEST(ULog, RpmTopicInstancesGiveRotorSpeeds) {
  ULogWriter w;
  w.format("rpm", "uint64_t timestamp;float indicated_frequency_rpm;float estimated_accurancy_rpm");
  w.format("vehicle_local_position", "uint64_t timestamp;float vx;float vy;float vz");
  w.format("vehicle_attitude", "uint64_t timestamp;float[4] q");
  w.format("sensor_combined", "uint64_t timestamp;float[3] gyro_rad;float[3] accelerometer_m_s2");
  const auto r0 = w.subscribe("rpm", 0), r1 = w.subscribe("rpm", 1), lp = w.subscribe("vehicle_local_position"),
             att = w.subscribe("vehicle_attitude"), sc = w.subscribe("sensor_combined");
  for (int k = 0; k < 5; ++k) {
    const std::uint64_t t = 1000 * std::uint64_t(k + 1);
    w.data(r0, ULogPayload().put(t).put(600.0f).put(1.0f).bytes());
    w.data(r1, ULogPayload().put(t - 10).put(1200.0f).put(1.0f).bytes());
    w.data(lp, ULogPayload().put(t).put(0.f).put(0.f).put(0.f).bytes());
    w.data(att, ULogPayload().put(t).put(1.f).put(0.f).put(0.f).put(0.f).bytes());
    w.data(sc, ULogPayload().put(t).put(0.f).put(0.f).put(0.f).put(0.f).put(0.f).put(-9.8f).bytes());
  }
  ULogFile u;
  ASSERT_FALSE(u.parse(w.bytes().data(), w.bytes().size()));
  FlightLog log;
  const Error e = flightLogFromULog(u, 2, log);
  ASSERT_FALSE(e) << e.message;
  ASSERT_EQ(log.rotorSpeed.dim, 2);
  EXPECT_NEAR(log.rotorSpeed.at(2, 0), 600 * 2 * kPi / 60, 1e-9);
  EXPECT_NEAR(log.rotorSpeed.at(2, 1), 1200 * 2 * kPi / 60, 1e-9);
  EXPECT_TRUE(contains(flightLogFromULog(u, 3, log).message, "no instance 2"));
}

Error parseBytes(const std::vector<std::uint8_t>& b) {
  ULogFile u;
  return u.parse(b.data(), b.size());
}

TEST(ULog, EveryMalformedFileGetsItsOwnError) {
  const std::vector<std::uint8_t> good = sampleLog().bytes();
  EXPECT_TRUE(contains(parseBytes({}).message, "too short"));
  {
    auto b = good;
    b[1] = 'X';
    EXPECT_TRUE(contains(parseBytes(b).message, "magic"));
  }
  {
    ULogWriter w;
    w.format("a", "uint64_t timestamp;missing_t[2] m");
    w.subscribe("a");
    EXPECT_TRUE(contains(parseBytes(w.bytes()).message, "undefined type"));
  }
  {
    ULogWriter w;
    w.format("a", "uint64_t timestamp;float x");
    w.subscribe("b");
    EXPECT_TRUE(contains(parseBytes(w.bytes()).message, "undefined format"));
  }
  {
    ULogWriter w;
    w.format("a", "uint64_t timestamp;float x");
    w.subscribe("a");
    w.data(7, ULogPayload().put(std::uint64_t(1)).put(1.0f).bytes());
    EXPECT_TRUE(contains(parseBytes(w.bytes()).message, "never subscribed"));
  }
  {
    ULogWriter w;
    w.format("a", "uint64_t timestamp;float x");
    const auto id = w.subscribe("a");
    w.data(id, ULogPayload().put(std::uint64_t(1)).bytes());
    EXPECT_TRUE(contains(parseBytes(w.bytes()).message, "bytes, its format needs"));
  }
  {
    ULogWriter w;
    w.format("a", "uint64_t timestamp;float x;");
    w.format("a", "uint64_t timestamp;float y;");
    EXPECT_TRUE(contains(parseBytes(w.bytes()).message, "defined twice"));
  }
  {
    ULogWriter w;
    w.format("a", "uint64_t timestamp;floatx");
    EXPECT_TRUE(contains(parseBytes(w.bytes()).message, "not \"type name\""));
  }
  {
    ULogWriter w;
    w.format("a", "uint64_t timestamp;a self");
    w.subscribe("a");
    EXPECT_TRUE(contains(parseBytes(w.bytes()).message, "recursive"));
  }
  {
    auto b = good;
    b[16 + 3 + 8] = 0x02;  // an incompatible flag bit other than "data appended"
    EXPECT_TRUE(contains(parseBytes(b).message, "incompatible flag"));
  }
  {
    ULogWriter w;
    w.format("a", "uint64_t timestamp;float x");
    EXPECT_TRUE(contains(parseBytes(w.bytes()).message, "no subscriptions"));
  }
}

// The ULog specification: a parser ignores unknown messages, keeps what precedes a message the
// log ends inside of, and reads appended data as part of the data section.
TEST(ULog, FollowsTheSpecificationForCutLogsUnknownMessagesAndAppendedData) {
  const std::vector<std::uint8_t> good = sampleLog().bytes();
  for (std::size_t cut : {std::size_t(4), std::size_t(1)}) {  // inside the last message; inside its header
    auto b = good;
    b.resize(b.size() - cut);
    ULogFile u;
    const Error e = u.parse(b.data(), b.size());
    ASSERT_FALSE(e) << e.message;
    ASSERT_EQ(u.warnings().size(), 1u);
    EXPECT_TRUE(contains(u.warnings()[0], "ends inside a message")) << u.warnings()[0];
    EXPECT_EQ(u.find("esc_status")->samples, 20u);
  }
  {
    auto b = good;
    for (char c : {'Z', 'Z', 'y'}) b.insert(b.end(), {2, 0, std::uint8_t(c), 0xAB, 0xCD});
    ULogFile u;
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    ASSERT_EQ(u.warnings().size(), 2u);
    EXPECT_TRUE(contains(u.warnings()[0], "2 message(s) of unknown type 0x5a")) << u.warnings()[0];
  }
  {
    // a log cut inside a data message, then appended data (flag bit set, offset recorded)
    ULogWriter w;
    w.format("a", "uint64_t timestamp;float x");
    const auto id = w.subscribe("a");
    w.data(id, ULogPayload().put(std::uint64_t(1)).put(1.0f).bytes());
    w.data(id, ULogPayload().put(std::uint64_t(2)).put(2.0f).bytes());
    auto b = w.bytes();
    b.resize(b.size() - 3);  // the second message loses its last bytes
    const std::uint64_t off = b.size();
    ULogWriter tail;
    tail.data(id, ULogPayload().put(std::uint64_t(3)).put(3.0f).bytes());
    b.insert(b.end(), tail.bytes().begin() + 16 + 43, tail.bytes().end());  // its data message only
    b[16 + 3 + 8] = 1;                                                      // incompat_flags[0]: data appended
    for (int i = 0; i < 8; ++i) b[16 + 3 + 16 + std::size_t(i)] = std::uint8_t(off >> (8 * i));
    ULogFile u;
    const Error e = u.parse(b.data(), b.size());
    ASSERT_FALSE(e) << e.message;
    const ULogSubscription* s = u.find("a");
    ASSERT_EQ(s->samples, 2u);
    EXPECT_EQ(ULogFile::value(*s, 1, u.locate(*s->format, "x")), 3.0);
    ASSERT_EQ(u.warnings().size(), 1u);
    EXPECT_TRUE(contains(u.warnings()[0], "before the appended data")) << u.warnings()[0];
  }
}

/// A log with the four topics the fit needs; hook changes sample k's payload values.
std::vector<std::uint8_t> minimalLog(std::uint64_t (*stamp)(int), float accelZ100 = -9.8f) {
  ULogWriter w;
  w.format("esc_report", "uint64_t timestamp;int32_t esc_rpm");
  w.format("esc_status", "uint64_t timestamp;esc_report[4] esc");
  w.format("vehicle_local_position", "uint64_t timestamp;float vx;float vy;float vz");
  w.format("vehicle_attitude", "uint64_t timestamp;float[4] q");
  w.format("sensor_combined", "uint64_t timestamp;float[3] gyro_rad;float[3] accelerometer_m_s2");
  const auto esc = w.subscribe("esc_status"), lp = w.subscribe("vehicle_local_position"),
             att = w.subscribe("vehicle_attitude"), sc = w.subscribe("sensor_combined");
  for (int k = 0; k < 200; ++k) {
    const std::uint64_t t = stamp(k);
    ULogPayload e;
    e.put(t);
    for (int i = 0; i < 4; ++i) e.put(t).put(std::int32_t(6000));
    w.data(esc, e.bytes());
    w.data(lp, ULogPayload().put(t).put(0.f).put(0.f).put(0.f).bytes());
    w.data(att, ULogPayload().put(t).put(1.f).put(0.f).put(0.f).put(0.f).bytes());
    w.data(sc,
           ULogPayload().put(t).put(0.f).put(0.f).put(0.f).put(0.f).put(0.f).put(k == 100 ? accelZ100 : -9.8f).bytes());
  }
  return w.bytes();
}

TEST(ULog, TimeGoingBackwardsAndImplausibleValuesAreErrorsWithTheirOffset) {
  FlightLog log;
  ULogFile u;
  {
    const auto b = minimalLog([](int k) { return std::uint64_t(10000000 + 4000 * k - (k >= 120 ? 2000000 : 0)); });
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    const Error e = flightLogFromULog(u, 4, log);
    EXPECT_TRUE(contains(e.message, "time goes backwards")) << e.message;
    EXPECT_TRUE(contains(e.message, "file offset")) << e.message;
  }
  {
    const auto b = minimalLog([](int k) { return std::uint64_t(10000000 + 4000 * (k / 2)); });  // each stamp twice
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    const Error e = flightLogFromULog(u, 4, log);
    ASSERT_FALSE(e) << e.message;
    EXPECT_EQ(log.rotorSpeed.size(), 100u);
    EXPECT_TRUE(contains(log.warnings[0], "100 repeated time stamps")) << log.warnings[0];
  }
  for (float bad : {1e30f, std::numeric_limits<float>::infinity(), std::nanf("")}) {
    const auto b = minimalLog([](int k) { return std::uint64_t(10000000 + 4000 * k); }, bad);
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    const Error e = flightLogFromULog(u, 4, log);
    EXPECT_TRUE(contains(e.message, "sensor_combined: accelerometer_m_s2[2]")) << e.message;
    EXPECT_TRUE(contains(e.message, "file offset")) << e.message;
  }
}

// A real log's bad samples (a telemetry glitch, a NaN while an estimator resets, a clock that
// steps back) end the read with a hint, or with --drop-bad-rows are skipped and counted.
TEST(ULog, BadSamplesAreDroppedAndCountedOnRequest) {
  FlightLog log;
  ULogFile u;
  for (float bad : {1e30f, std::nanf("")}) {
    const auto b = minimalLog([](int k) { return std::uint64_t(10000000 + 4000 * k); }, bad);
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    const Error e = flightLogFromULog(u, 4, log);
    EXPECT_TRUE(contains(e.message, "--drop-bad-rows")) << e.message;
    ASSERT_FALSE(flightLogFromULog(u, 4, log, true));
    EXPECT_EQ(log.accel.size(), 199u);
    EXPECT_EQ(log.gyro.size(), 200u);  // the same topic's other fields are read by their own pass
    bool counted = false;
    for (const auto& w : log.warnings) counted = counted || contains(w, "sensor_combined: 1 samples holding NaN/Inf");
    EXPECT_TRUE(counted);
  }
  // the clock steps 2 s back at sample 120 and never catches up within the log
  const auto b = minimalLog([](int k) { return std::uint64_t(10000000 + 4000 * k - (k >= 120 ? 2000000 : 0)); });
  ASSERT_FALSE(u.parse(b.data(), b.size()));
  EXPECT_TRUE(contains(flightLogFromULog(u, 4, log).message, "--drop-bad-rows"));
  ASSERT_FALSE(flightLogFromULog(u, 4, log, true));
  EXPECT_EQ(log.rotorSpeed.size(), 120u);
  bool counted = false;
  for (const auto& w : log.warnings) counted = counted || contains(w, "esc_status: 80 samples stamped before");
  EXPECT_TRUE(counted);
}

/// esc_status with an actuator_function per slot (values as given; 0: not set); with online,
/// esc_online_flags (slot 3 offline in samples 10-14; all flags 0 with online 2); with escCount > 0,
/// esc_count escCount (escCount - 1 in samples 30-34 when countDips).
std::vector<std::uint8_t> escFunctionLog(const std::array<int, 4>& function, bool changeHalfway = false, int online = 0,
                                         int escCount = 0, bool countDips = false) {
  ULogWriter w;
  w.format("esc_report", "uint64_t timestamp;int32_t esc_rpm;uint8_t actuator_function;uint8_t[3] _padding0");
  w.format("esc_status", online ? "uint64_t timestamp;uint8_t esc_online_flags;uint8_t[7] _padding0;esc_report[4] esc"
                         : escCount ? "uint64_t timestamp;uint8_t esc_count;uint8_t[7] _padding0;esc_report[4] esc"
                                    : "uint64_t timestamp;esc_report[4] esc");
  w.format("vehicle_local_position", "uint64_t timestamp;float vx;float vy;float vz");
  w.format("vehicle_attitude", "uint64_t timestamp;float[4] q");
  w.format("sensor_combined", "uint64_t timestamp;float[3] gyro_rad;float[3] accelerometer_m_s2");
  const auto esc = w.subscribe("esc_status"), lp = w.subscribe("vehicle_local_position"),
             att = w.subscribe("vehicle_attitude"), sc = w.subscribe("sensor_combined");
  for (int k = 0; k < 50; ++k) {
    const std::uint64_t t = 1000000 + 4000 * std::uint64_t(k);
    ULogPayload e;
    e.put(t);
    if (online) e.put(std::uint8_t(online == 2 ? 0 : k >= 10 && k < 15 ? 0x7 : 0xf)).pad(7);
    if (!online && escCount) e.put(std::uint8_t(countDips && k >= 30 && k < 35 ? escCount - 1 : escCount)).pad(7);
    for (int i = 0; i < 4; ++i) {
      const int f = changeHalfway && k >= 25 ? function[std::size_t(3 - i)] : function[std::size_t(i)];
      e.put(t).put(std::int32_t(6000 + 100 * i)).put(std::uint8_t(f)).pad(3);
    }
    w.data(esc, e.bytes());
    w.data(lp, ULogPayload().put(t).put(0.f).put(0.f).put(0.f).bytes());
    w.data(att, ULogPayload().put(t).put(1.f).put(0.f).put(0.f).put(0.f).bytes());
    w.data(sc, ULogPayload().put(t).put(0.f).put(0.f).put(0.f).put(0.f).put(0.f).put(-9.8f).bytes());
  }
  return w.bytes();
}

// ESC telemetry comes in output order; Motor1..N of the airframe follow actuator_function.
TEST(ULog, EscSlotsFollowTheirActuatorFunction) {
  const double rad = 2 * kPi / 60;
  FlightLog log;
  ULogFile u;
  auto rpmOfMotor = [&](int motor) { return log.rotorSpeed.at(0, motor) / rad; };
  auto warned = [&](const char* what) {
    for (const auto& w : log.warnings)
      if (contains(w, what)) return true;
    return false;
  };
  {
    const auto b = escFunctionLog({103, 101, 104, 102});  // slot 0 drives Motor3, slot 1 Motor1, ...
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    ASSERT_FALSE(flightLogFromULog(u, 4, log));
    EXPECT_NEAR(rpmOfMotor(0), 6100, 1e-6);
    EXPECT_NEAR(rpmOfMotor(1), 6300, 1e-6);
    EXPECT_NEAR(rpmOfMotor(2), 6000, 1e-6);
    EXPECT_NEAR(rpmOfMotor(3), 6200, 1e-6);
    EXPECT_TRUE(warned("from ESC slots 1,3,0,2"));
  }
  {
    const auto b = escFunctionLog({101, 102, 103, 104});  // in order: no warning
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    ASSERT_FALSE(flightLogFromULog(u, 4, log));
    EXPECT_NEAR(rpmOfMotor(3), 6300, 1e-6);
    EXPECT_FALSE(warned("esc_status"));
  }
  for (const auto& f : {std::array<int, 4>{0, 0, 0, 0}, std::array<int, 4>{101, 101, 103, 104}}) {
    const auto b = escFunctionLog(f);  // not set, or one motor twice: slot order, said so
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    ASSERT_FALSE(flightLogFromULog(u, 4, log));
    EXPECT_NEAR(rpmOfMotor(0), 6000, 1e-6);
    EXPECT_NEAR(rpmOfMotor(2), 6200, 1e-6);
    EXPECT_TRUE(warned("ESC slot order"));
  }
  {
    const auto b = escFunctionLog({103, 101, 104, 102}, true);  // reassigned halfway: the first kept, said so
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    ASSERT_FALSE(flightLogFromULog(u, 4, log));
    EXPECT_NEAR(rpmOfMotor(0), 6100, 1e-6);
    EXPECT_TRUE(warned("actuator_function changes within the log (25 samples"));
  }
  {
    const auto b = escFunctionLog({101, 102, 103, 104}, false, 1);  // Motor4's ESC offline in 5 samples
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    ASSERT_FALSE(flightLogFromULog(u, 4, log));
    EXPECT_EQ(log.rotorSpeed.size(), 45u);
    EXPECT_NEAR(log.rotorSpeed.t[10] - log.rotorSpeed.t[9], 0.024, 1e-9);
    EXPECT_TRUE(warned("esc_status: 5 samples skipped: a motor's ESC not flagged online"));
    ASSERT_FALSE(flightLogFromULog(u, 3, log));  // a tricopter's three ESCs were online throughout
    EXPECT_EQ(log.rotorSpeed.size(), 50u);
  }
  {
    const auto b = escFunctionLog({101, 102, 103, 104}, false, 2);  // flags never set: not maintained
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    ASSERT_FALSE(flightLogFromULog(u, 4, log));
    EXPECT_EQ(log.rotorSpeed.size(), 50u);
  }
}

// esc_count: the ESCs reporting. A sample that counts fewer than the motors' slots does not
// measure them all (skipped, counted); a log that never counts enough is refused: the vehicle
// has more rotors than the log (PX4 logs 8 slots, the unused ones at zero rpm).
TEST(ULog, EscCountBelowTheMotorsSlotsIsSkippedOrRefused) {
  FlightLog log;
  ULogFile u;
  {
    const auto b = escFunctionLog({101, 102, 103, 104}, false, 0, 4, true);  // 3 ESCs in samples 30-34
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    ASSERT_FALSE(flightLogFromULog(u, 4, log));
    EXPECT_EQ(log.rotorSpeed.size(), 45u);
    bool warned = false;
    for (const auto& w : log.warnings)
      warned = warned || (contains(w, "5 samples skipped") && contains(w, "esc_count"));
    EXPECT_TRUE(warned);
    ASSERT_FALSE(flightLogFromULog(u, 3, log));  // three motors: counted in every sample
    EXPECT_EQ(log.rotorSpeed.size(), 50u);
  }
  {
    const auto b = escFunctionLog({101, 102, 103, 104}, false, 0, 3);  // 3 ESCs throughout, 4 motors
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    const Error e = flightLogFromULog(u, 4, log);
    ASSERT_TRUE(e);
    EXPECT_TRUE(contains(e.message, "reports at most 3 ESCs (esc_count)")) << e.message;
    EXPECT_FALSE(flightLogFromULog(u, 3, log));
  }
  {
    const auto b = escFunctionLog({101, 102, 103, 104}, false, 0, 0);  // no esc_count: as before
    ASSERT_FALSE(u.parse(b.data(), b.size()));
    ASSERT_FALSE(flightLogFromULog(u, 4, log));
    EXPECT_EQ(log.rotorSpeed.size(), 50u);
  }
}

/// A log whose vehicle_local_position flags its velocity valid from sample velocityFrom (but for
/// sample 20) and its position from sample 10, of 40.
ULogWriter flaggedLog(int velocityFrom) {
  ULogWriter w;
  w.format("esc_report", "uint64_t timestamp;int32_t esc_rpm");
  w.format("esc_status", "uint64_t timestamp;esc_report[4] esc");
  w.format("vehicle_local_position",
           "uint64_t timestamp;float x;float y;float z;float vx;float vy;float vz;bool xy_valid;bool z_valid;"
           "bool v_xy_valid;bool v_z_valid;uint8_t[4] _padding0");
  w.format("vehicle_attitude", "uint64_t timestamp;float[4] q");
  w.format("sensor_combined", "uint64_t timestamp;float[3] gyro_rad;float[3] accelerometer_m_s2");
  const auto esc = w.subscribe("esc_status"), lp = w.subscribe("vehicle_local_position"),
             att = w.subscribe("vehicle_attitude"), sc = w.subscribe("sensor_combined");
  for (int k = 0; k < 40; ++k) {
    const std::uint64_t t = 1000000 + 4000 * std::uint64_t(k);
    ULogPayload e;
    e.put(t);
    for (int i = 0; i < 4; ++i) e.put(t).put(std::int32_t(6000));
    w.data(esc, e.bytes());
    const std::uint8_t pos = k >= 10, vel = k >= velocityFrom && k != 20;  // velocity lost for one sample
    w.data(lp, ULogPayload()
                   .put(t)
                   .put(0.f)
                   .put(0.f)
                   .put(0.f)
                   .put(1.f)
                   .put(0.f)
                   .put(0.f)
                   .put(pos)
                   .put(pos)
                   .put(vel)
                   .put(vel)
                   .pad(4)
                   .bytes());
    w.data(att, ULogPayload().put(t).put(1.f).put(0.f).put(0.f).put(0.f).bytes());
    w.data(sc, ULogPayload().put(t).put(0.f).put(0.f).put(0.f).put(0.f).put(0.f).put(-9.8f).bytes());
  }
  return w;
}

// PX4's local position before the estimator has aiding (or while it dead-reckons) is flagged
// invalid: those samples are not measurements of the vehicle's motion.
TEST(ULog, SamplesTheEstimatorFlagsInvalidAreSkipped) {
  const ULogWriter w = flaggedLog(5);
  ULogFile u;
  ASSERT_FALSE(u.parse(w.bytes().data(), w.bytes().size()));
  FlightLog log;
  ASSERT_FALSE(flightLogFromULog(u, 4, log));
  EXPECT_EQ(log.velocity.size(), 34u);
  EXPECT_EQ(log.position.size(), 30u);
  EXPECT_NEAR(log.velocity.t[0], 1.02, 1e-9);
  bool v = false, p = false;
  for (const auto& m : log.warnings) {
    v = v || contains(m, "vehicle_local_position: 6 samples skipped: velocity flagged invalid");
    p = p || contains(m, "vehicle_local_position: 10 samples skipped: position flagged invalid");
  }
  EXPECT_TRUE(v);
  EXPECT_TRUE(p);
}

// Every velocity flagged invalid: the error names the stream and why its samples were skipped.
TEST(ULog, AStreamFlaggedInvalidThroughoutIsNamedInTheError) {
  const ULogWriter w = flaggedLog(40);
  ULogFile u;
  ASSERT_FALSE(u.parse(w.bytes().data(), w.bytes().size()));
  FlightLog log;
  const Error e = flightLogFromULog(u, 4, log);
  ASSERT_TRUE(e);
  EXPECT_TRUE(contains(e.message, "velocity: 0 samples kept, at least 2 needed")) << e.message;
  EXPECT_TRUE(contains(e.message, "40 samples skipped: velocity flagged invalid")) << e.message;
}

TEST(ULog, MissingTopicsAreNamed) {
  ULogWriter w;
  w.format("vehicle_local_position", "uint64_t timestamp;float vx;float vy;float vz");
  const auto lp = w.subscribe("vehicle_local_position");
  for (int k = 0; k < 3; ++k)
    w.data(lp, ULogPayload().put(std::uint64_t(1000 * (k + 1))).put(0.f).put(0.f).put(0.f).bytes());
  ULogFile u;
  ASSERT_FALSE(u.parse(w.bytes().data(), w.bytes().size()));
  FlightLog log;
  const Error e = flightLogFromULog(u, 4, log);
  EXPECT_TRUE(contains(e.message, "esc_status")) << e.message;
}

// --- CSV --------------------------------------------------------------------------------------

CsvMapping fluEnuMapping() {
  CsvMapping m;
  m.time.columns = {"t"};
  m.time.scale = 1e-3;  // ms
  m.rotorSpeed.columns = {"w1", "w2"};
  m.rotorSpeed.scale = 2 * kPi / 60;  // rpm
  m.gyro.columns = {"p", "q", "r"};
  m.velocity.columns = {"ve", "vn", "vu"};
  m.attitude.columns = {"qx", "qy", "qz", "qw"};
  m.attitudeXyzw = m.bodyFlu = m.earthEnu = true;
  return m;
}

TEST(Csv, UnitsAndFramesConvertToSiNedFrd) {
  const std::string text =
      "t,w1,w2,p,q,r,ve,vn,vu,qx,qy,qz,qw\n"
      "0,6000,3000,0.1,0.2,0.3,1,2,3,0,0,0,1\n"
      "10,6000,3000,0.1,0.2,0.3,1,2,3,0,0,0.70710678,0.70710678\n";
  FlightLog log;
  const Error e = readMappedCsvText(text, fluEnuMapping(), log);
  ASSERT_FALSE(e) << e.message;
  EXPECT_NEAR(log.rotorSpeed.t[1], 0.01, 1e-12);
  EXPECT_NEAR(log.rotorSpeed.at(0, 0), 6000 * 2 * kPi / 60, 1e-9);
  EXPECT_NEAR(log.gyro.at(0, 1), -0.2, 1e-12);  // FLU -> FRD: y, z flip
  EXPECT_NEAR(log.gyro.at(0, 2), -0.3, 1e-12);
  EXPECT_NEAR(log.velocity.at(0, 0), 2, 1e-12);  // ENU -> NED: north, east, down
  EXPECT_NEAR(log.velocity.at(0, 1), 1, 1e-12);
  EXPECT_NEAR(log.velocity.at(0, 2), -3, 1e-12);
  // identity FLU->ENU attitude = nose east, level: NED yaw +90 deg
  const Quaternion<double> q0(log.attitude.at(0, 0), log.attitude.at(0, 1), log.attitude.at(0, 2),
                              log.attitude.at(0, 3));
  EXPECT_NEAR(yawOf(q0), kPi / 2, 1e-9);
  EXPECT_NEAR(eulerOf(q0).x(), 0, 1e-9);
  // ENU yaw +90 deg (nose north) -> NED yaw 0
  const Quaternion<double> q1(log.attitude.at(1, 0), log.attitude.at(1, 1), log.attitude.at(1, 2),
                              log.attitude.at(1, 3));
  EXPECT_NEAR(wrapPi(yawOf(q1)), 0, 1e-6);
}

TEST(Csv, BadRowsAreNamed) {
  const std::string head = "t,w1,w2,p,q,r,ve,vn,vu,qx,qy,qz,qw\n";
  const std::string row0 = "0,1,1,0,0,0,0,0,0,0,0,0,1\n", row1 = "10,1,1,0,0,0,0,0,0,0,0,0,1\n";
  FlightLog log;
  EXPECT_TRUE(contains(readMappedCsvText("", fluEnuMapping(), log).message, "empty"));
  EXPECT_TRUE(contains(readMappedCsvText("t,w1\n0,1\n", fluEnuMapping(), log).message, "not in the header"));
  EXPECT_TRUE(contains(readMappedCsvText(head + row0 + "5,1,1\n", fluEnuMapping(), log).message, "fields"));
  EXPECT_TRUE(contains(readMappedCsvText(head + row0 + "5,1,x,0,0,0,0,0,0,0,0,0,1\n", fluEnuMapping(), log).message,
                       "not a number"));
  const std::string nanRow = "5,nan,1,0,0,0,0,0,0,0,0,0,1\n";
  EXPECT_TRUE(contains(readMappedCsvText(head + row0 + nanRow + row1, fluEnuMapping(), log).message, "NaN"));
  ReadOptions drop;
  drop.dropBadRows = true;
  ASSERT_FALSE(readMappedCsvText(head + row0 + nanRow + row1, fluEnuMapping(), log, drop));
  EXPECT_EQ(log.rotorSpeed.size(), 2u);
  EXPECT_EQ(log.warnings.size(), 1u);
  EXPECT_TRUE(contains(readMappedCsvText(head + row1 + row0, fluEnuMapping(), log).message, "non-monotonic"));
  EXPECT_TRUE(contains(readMappedCsvText(head + row0 + "20,1,1,0,0,0,0,0,0,0,0,0,0\n", fluEnuMapping(), log).message,
                       "unit quaternion"));
  EXPECT_TRUE(contains(readMappedCsvText(head + row0, fluEnuMapping(), log).message, "fewer than two"));
}

TEST(Csv, ImplausibleCellsAndSizesBeyondTheLimitsAreNamed) {
  const std::string head = "t,w1,w2,p,q,r,ve,vn,vu,qx,qy,qz,qw\n";
  const std::string row0 = "0,1,1,0,0,0,0,0,0,0,0,0,1\n", row2 = "20,1,1,0,0,0,0,0,0,0,0,0,1\n";
  FlightLog log;
  for (const char* bad : {"10,1,1,0,0,0,0,0,1e30,0,0,0,1\n", "10,1,1,0,0,0,0,0,1e999,0,0,0,1\n",
                          "10,1,1,1e300,0,0,0,0,0,0,0,0,1\n", "10,1e9,1,0,0,0,0,0,0,0,0,0,1\n"}) {
    const Error e = readMappedCsvText(head + row0 + bad + row2, fluEnuMapping(), log);
    EXPECT_TRUE(contains(e.message, "line 3")) << e.message;
    ReadOptions drop;
    drop.dropBadRows = true;
    ASSERT_FALSE(readMappedCsvText(head + row0 + bad + row2, fluEnuMapping(), log, drop));
    EXPECT_EQ(log.rotorSpeed.size(), 2u);
    EXPECT_TRUE(contains(log.warnings.at(0), "first at line 3")) << log.warnings.at(0);
  }
  EXPECT_TRUE(
      contains(readMappedCsvText(head + row0 + "10,1,1,0,0,0,0,0,1e30,0,0,0,1\n" + row2, fluEnuMapping(), log).message,
               "column \"vu\": 1e+30 (velocity) is beyond the plausible magnitude"));
  // the simulator schema with more tachometers than any vehicle has: an error, not a stack overflow
  std::string sim = "t_s,true_px";
  for (int i = 1; i <= 400; ++i) sim += ",tach" + std::to_string(i);
  sim += ",gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,est_vx,est_vy,est_vz,est_qw,est_qx,est_qy,est_qz\n";
  EXPECT_TRUE(contains(readCsvText(sim, nullptr, log).message, "400 tachometer columns, more than the limit of 16"));
  CsvMapping many = fluEnuMapping();
  for (int i = 3; i <= 17; ++i) many.rotorSpeed.columns.push_back("w" + std::to_string(i));
  EXPECT_TRUE(contains(readMappedCsvText(head + row0, many, log).message, "limit is 1 to 16"));
  std::string wide;
  for (int i = 0; i < 5000; ++i) wide += "c" + std::to_string(i) + ",";
  EXPECT_TRUE(contains(readMappedCsvText(wide + "\n", fluEnuMapping(), log).message, "more than the limit of 4096"));
  EXPECT_TRUE(contains(readMappedCsvText(head + std::string(kMaxLineBytes + 1, '1'), fluEnuMapping(), log).message,
                       "longer than the limit"));
  // the streams' memory is bounded while reading
  std::string rows = head;
  for (int i = 0; i < 2000; ++i) rows += std::to_string(i) + ",1,1,0,0,0,0,0,0,0,0,0,1\n";
  ReadOptions small;
  small.maxBytes = 64 << 10;
  EXPECT_TRUE(contains(readMappedCsvText(rows, fluEnuMapping(), log, small).message, "memory limit of 0 MiB"));
}

TEST(Csv, VehicleFilesRejectImplausibleGeometry) {
  auto vehicle = [](const std::string& rotor0) {
    return R"({"mass_kg": 2, "inertia_kg_m2": [0.02, 0.02, 0.04], "rotors": [)" + rotor0 +
           R"(, {"position": [-0.2, -0.2, 0], "spin": "cw"}]})";
  };
  VehicleModel m;
  io::Json v;
  for (const char* bad :
       {R"({"position": [0.2, 0.2, 0], "spin": "ccw", "normal": [1e300, 1e300, 0]})",
        R"({"position": [0.2, 0.2, 0], "spin": "ccw", "normal": [0, 0, 0.1]})",
        R"({"position": [1e6, 0.2, 0], "spin": "ccw"})", R"({"position": [0.2, 0.2], "spin": "ccw"})"}) {
    ASSERT_TRUE(io::parseJson(vehicle(bad), v));
    EXPECT_TRUE(parseVehicle(v, m)) << bad;
  }
  ASSERT_TRUE(
      io::parseJson(vehicle(R"({"position": [0.2, 0.2, 0], "spin": "ccw", "normal": [0, 0.0175, 0.9998]})"), v));
  const Error e = parseVehicle(v, m);
  ASSERT_FALSE(e) << e.message;
  EXPECT_NEAR(m.rotors[0].normal.norm(), 1.0, 1e-12);
}

TEST(Csv, MappingFilesAreValidated) {
  CsvMapping m;
  EXPECT_TRUE(contains(parseMapping("{}", m).message, "format"));
  EXPECT_TRUE(
      contains(parseMapping(R"({"format":"mars-csv-mapping","time":{"column":"t"}})", m).message, "rotor_speed"));
  EXPECT_TRUE(contains(
      parseMapping(
          R"({"format":"mars-csv-mapping","time":{"column":"t","unit":"fortnight"},"rotor_speed":{"columns":["a"]}})",
          m)
          .message,
      "unit"));
  std::string text;
  ASSERT_FALSE(readFileText(MARS_SOURCE_DIR "/identify/mappings/indiflight.json", text));
  const Error e = parseMapping(text, m);
  ASSERT_FALSE(e) << e.message;
  ASSERT_TRUE(m.hasVehicle);
  EXPECT_TRUE(m.vehicle.perUnitMass);
  ASSERT_EQ(m.vehicle.rotors.size(), 4u);
  // Betaflight QUADX: motor 1 rear-right CW (yaw effect -): epsilon +1 in our convention
  EXPECT_EQ(m.vehicle.rotors[0].epsilon, 1.0);
  EXPECT_LT(m.vehicle.rotors[0].position.x(), 0);
  EXPECT_GT(m.vehicle.rotors[0].position.y(), 0);
  EXPECT_EQ(m.vehicle.rotors[1].epsilon, -1.0);
  EXPECT_EQ(m.air, CsvMapping::Air::Still);  // indoors, under motion capture
  // "air": still, moving, absent; anything else is refused with the choices
  const std::string base = R"({"format":"mars-csv-mapping","time":{"column":"t"},"rotor_speed":{"columns":["a"]},)"
                           R"("gyro":{"columns":["g","h","i"]},"velocity":{"columns":["u","v","w"]},)"
                           R"("attitude":{"columns":["qw","qx","qy","qz"]})";
  ASSERT_FALSE(parseMapping(base + "}", m));
  EXPECT_EQ(m.air, CsvMapping::Air::Unspecified);
  ASSERT_FALSE(parseMapping(base + R"(,"air":"moving"})", m));
  EXPECT_EQ(m.air, CsvMapping::Air::Moving);
  EXPECT_TRUE(contains(parseMapping(base + R"(,"air":"calm"})", m).message, "still"));
  EXPECT_TRUE(contains(parseMapping(base + R"(,"air":1})", m).message, "moving"));
}

TEST(Csv, SimulationHeaderIsDetected) {
  int n = 0;
  EXPECT_TRUE(isSimulationHeader("t_s,true_px,true_py,x,tach1,tach2,tach3,tach4,cmd1", &n));
  EXPECT_EQ(n, 4);
  EXPECT_FALSE(isSimulationHeader("time,a,b", &n));
}

}  // namespace
