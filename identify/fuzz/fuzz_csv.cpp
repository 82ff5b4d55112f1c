// Fuzz target: the CSV reader with the simulation mapping and a generic mapping (FLU/ENU, rpm).
#include <string_view>

#include "csv_reader.hpp"
#include "fuzz_common.hpp"

using namespace mars::identify;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  FlightLog log;
  (void)readMappedCsvText(text, simulationMapping(4), log);
  CsvMapping m;
  m.time.columns = {"t"};
  m.rotorSpeed.columns = {"w1", "w2"};
  m.rotorSpeed.scale = 0.1047;
  m.gyro.columns = {"p", "q", "r"};
  m.velocity.columns = {"vx", "vy", "vz"};
  m.attitude.columns = {"qx", "qy", "qz", "qw"};
  m.attitudeXyzw = m.bodyFlu = m.earthEnu = true;
  ReadOptions opt;
  opt.dropNonFinite = size % 2 == 0;
  (void)readMappedCsvText(text, m, log, opt);
  int rotors = 0;
  (void)isSimulationHeader(text.substr(0, text.find('\n')), &rotors);
  return 0;
}

std::vector<std::string> marsFuzzSeeds() {
  return {"t,w1,w2,p,q,r,vx,vy,vz,qx,qy,qz,qw\n0,100,101,0,0,0,1,0,0,0,0,0,1\n0.01,100,101,0.1,0,0,1,0,0,0,0,0,1\n",
          "t,w1,w2,p,q,r,vx,vy,vz,qx,qy,qz,qw\r\n0,nan,1,0,0,0,1,0,0,0,0,0,1\r\n0.01,\"5\",1e3,0,0,0,1,0,0,0,0,0,1\r\n"};
}
