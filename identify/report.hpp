#pragma once
/// @file
/// Outputs of mars-identify: the coefficient file (JSON, with standard errors and
/// provenance), a Markdown fit report, the fitted-against-measured series (CSV) and its plot.
/// main.cpp writes them as one OutputSet (output_set.hpp): all of them, or none.

#include <string>

#include "fit.hpp"

namespace mars::identify {

/// One flight scored with coefficients fitted on the other flights (leave-one-flight-out).
struct FlightScore {
  std::string log;
  std::size_t samples{0};
  std::vector<ChannelFit> channels;  ///< r2Test/rmsTest: on this flight; r2Train: the fit on the others
};

/// Coefficient file text: io::coefficientsJson plus "std_error" and "fit" members (with the
/// leave-one-flight-out R^2 when given).
std::string coefficientJson(const FitResult& r, const std::string& source, const VehicleModel& veh,
                            const std::vector<FlightScore>& crossFlight = {});

/// Markdown report: parameters with standard errors, training and held-out RMS and R^2, the
/// cross-flight table, warnings, solver.
std::string fitReport(const FitResult& r, const Samples& s, const std::string& source, const VehicleModel& veh,
                      const FitOptions& opt, const std::vector<FlightScore>& crossFlight = {});

/// The series as CSV (t, test flag, thrust and torques measured, fitted, compensated).
std::string seriesCsv(const FitResult& r);

}  // namespace mars::identify
