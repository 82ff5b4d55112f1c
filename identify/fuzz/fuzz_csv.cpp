// Fuzz target: every CSV reader path. The input is CSV text, optionally preceded by a mapping
// file and a line "===": the simulator schema detected from the header (any tachometer count),
// the mapping given in the input (any rotor count), and generated FLU/ENU mappings whose rotor
// count (1 to 20, beyond the limit on purpose) comes from the input's first byte.
#include <string>
#include <string_view>

#include "csv_reader.hpp"
#include "fuzz_common.hpp"

using namespace mars::identify;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  ReadOptions opt;
  opt.dropBadRows = size % 2 == 0;
  opt.maxBytes = std::size_t(1) << 20;
  FlightLog log;
  const std::size_t split = text.find("\n===\n");
  if (split != std::string_view::npos) {
    CsvMapping given;
    if (!parseMapping(text.substr(0, split), given)) (void)readCsvText(text.substr(split + 5), &given, log, opt);
    text = text.substr(split + 5);
  }
  (void)readCsvText(text, nullptr, log, opt);  // simulator schema, or the error that it is not
  (void)readMappedCsvText(text, simulationMapping(4), log, opt);
  CsvMapping m;
  m.time.columns = {"t"};
  const int rotors = size ? 1 + data[0] % 20 : 2;
  for (int i = 1; i <= rotors; ++i) m.rotorSpeed.columns.push_back("w" + std::to_string(i));
  m.rotorSpeed.scale = 0.1047;
  m.gyro.columns = {"p", "q", "r"};
  m.velocity.columns = {"vx", "vy", "vz"};
  m.attitude.columns = {"qx", "qy", "qz", "qw"};
  m.attitudeXyzw = m.bodyFlu = m.earthEnu = true;
  (void)readMappedCsvText(text, m, log, opt);
  int n = 0;
  (void)isSimulationHeader(text.substr(0, text.find('\n')), &n);
  return 0;
}

std::vector<std::string> marsFuzzSeeds() {
  return {
      "\x01t,w1,w2,p,q,r,vx,vy,vz,qx,qy,qz,qw\n0,100,101,0,0,0,1,0,0,0,0,0,1\n0.01,100,101,0.1,0,0,1,0,0,0,0,0,1\n",
      "\x01t,w1,w2,p,q,r,vx,vy,vz,qx,qy,qz,qw\r\n0,nan,1,0,0,0,1,0,0,0,0,0,1\r\n0.01,\"5\",1e3,0,0,0,1,0,0,0,0,0,1\r\n",
      "t_s,true_px,tach1,tach2,tach3,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,est_vx,est_vy,est_vz,est_qw,est_qx,est_qy,"
      "est_qz,pad\n0,0,1,2,3,0,0,0,0,0,-9.8,0,0,0,1,0,0,0,0\n0.004,0,1,2,3,0,0,0,1e30,0,-9.8,0,0,0,1,0,0,0,0\n",
      R"({"format":"mars-csv-mapping","version":1,"time":{"column":"t","unit":"ms"},
              "rotor_speed":{"columns":["a","b","c"],"unit":"rpm"},"gyro":{"columns":["p","q","r"],"unit":"deg/s"},
              "accel":{"columns":["ax","ay","az"],"unit":"g"},
              "velocity":{"columns":["u","v","w"]},"attitude":{"columns":["x","y","z","w"],"order":"xyzw"}}
===
t,a,b,c,p,q,r,ax,ay,az,u,v,w,x,y,z,w
0,1,2,3,0,0,0,0,0,-1,0,0,0,0,0,0,1
1,1,2,3,0,0,0,0,0,-1,0,0,0,0,0,0,1
)"};
}
