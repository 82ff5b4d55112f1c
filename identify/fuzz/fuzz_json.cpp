// Fuzz target: the JSON layer (nlohmann-json with mars' depth, duplicate-key and number checks),
// the mapping and vehicle parsers, and the coefficient loader.
#include <mars/io/coefficients.hpp>
#include <string_view>

#include "csv_reader.hpp"
#include "fuzz_common.hpp"

using namespace mars::identify;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  CsvMapping m;
  (void)parseMapping(text, m);
  mars::io::CoefficientSet c;
  if (mars::io::parseCoefficients(text, c)) {
    auto af = mars::x500<double>();
    mars::TorqueCompensation<double> comp;
    (void)mars::io::applyCoefficients(c, af, comp);
    mars::io::CoefficientSet again;
    if (!mars::io::parseCoefficients(mars::io::dumpJson(mars::io::coefficientsJson(c)), again)) __builtin_trap();
  }
  mars::io::Json v;
  if (mars::io::parseJson(text, v)) {
    mars::io::Json again;
    if (!mars::io::parseJson(mars::io::dumpJson(v), again)) __builtin_trap();  // what we write, we read
    VehicleModel veh;
    (void)parseVehicle(v, veh);
  }
  return 0;
}

std::vector<std::string> marsFuzzSeeds() {
  mars::io::CoefficientSet c;
  c.rotor.a = 1e-5;
  return {mars::io::dumpJson(mars::io::coefficientsJson(c)),
          R"({"format":"mars-csv-mapping","version":1,"time":{"column":"t","unit":"ms"},
              "rotor_speed":{"columns":["a","b"],"unit":"rpm"},"gyro":{"columns":["p","q","r"]},
              "velocity":{"columns":["u","v","w"]},"attitude":{"columns":["x","y","z","w"],"order":"xyzw"},
              "body_frame":"FLU","earth_frame":"ENU",
              "vehicle":{"mass_kg":null,"inertia_kg_m2":[1,1,2],"rotors":[{"position":[1,0,0],"spin":"cw"},
              {"position":[-1,0,0],"spin":"ccw","normal":[0,0,1]}]}})",
          "[1, -2.5e-3, true, false, null, \"a\\u0041\\n\", {\"k\": [[]]}, 1e999]"};
}
