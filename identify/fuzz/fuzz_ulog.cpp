// Fuzz target: the ULog reader and the stream extraction on arbitrary bytes.
#include "fuzz_common.hpp"
#include "ulog.hpp"

using namespace mars::identify;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ULogFile u;
  if (u.parse(data, size)) return 0;
  FlightLog log;
  (void)flightLogFromULog(u, 4, log);
  (void)flightLogFromULog(u, 4, log, true);  // --drop-bad-rows
  for (const auto& s : u.subscriptions())
    for (const auto& f : s.format->fields) {
      const ULogLocator loc = u.locate(*s.format, f.name);
      if (loc.valid() && s.samples) (void)ULogFile::value(s, s.samples - 1, loc);
    }
  return 0;
}

std::vector<std::string> marsFuzzSeeds() {
  ULogWriter w(1000);
  w.format("esc_report",
           "uint64_t timestamp;int32_t esc_rpm;float esc_voltage;uint8_t actuator_function;uint8_t[3] _padding0");
  w.format("esc_status", "uint64_t timestamp;uint8_t esc_count;uint8_t[7] _padding0;esc_report[4] esc");
  w.format("vehicle_local_position", "uint64_t timestamp;float vx;float vy;float vz");
  w.format("vehicle_attitude", "uint64_t timestamp;float[4] q");
  w.format("vehicle_angular_velocity", "uint64_t timestamp;float[3] xyz");
  w.info("sys_name", "PX4");
  w.parameter("MC_ROLL_P", 6.5f);
  w.parameter("SYS_AUTOSTART", std::int32_t(4001));
  const auto esc = w.subscribe("esc_status"), lp = w.subscribe("vehicle_local_position"),
             att = w.subscribe("vehicle_attitude"), av = w.subscribe("vehicle_angular_velocity");
  for (int k = 0; k < 3; ++k) {
    const std::uint64_t t = 1000000 + 10000 * std::uint64_t(k);
    ULogPayload e;
    e.put(t).put(std::uint8_t(4)).pad(7);
    for (int i = 0; i < 4; ++i) e.put(t).put(std::int32_t(7000 + i)).put(16.0f).put(std::uint8_t(104 - i)).pad(3);
    w.data(esc, e.bytes());
    w.data(lp, ULogPayload().put(t).put(0.5f).put(0.0f).put(-0.1f).bytes());
    w.data(att, ULogPayload().put(t).put(1.0f).put(0.0f).put(0.0f).put(0.0f).bytes());
    w.data(av, ULogPayload().put(t).put(0.01f).put(0.0f).put(0.0f).bytes());
  }
  w.log(6, 1000000, "takeoff");
  w.dropout(20);
  const auto& b = w.bytes();
  return {std::string(b.begin(), b.end())};
}
