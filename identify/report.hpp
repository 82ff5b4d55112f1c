#pragma once
/// @file Outputs of mars-identify: the coefficient file (JSON, with standard errors and
/// provenance), a Markdown fit report, the fitted-against-measured series (CSV) and its plot.
/// main.cpp writes them as one OutputSet (output_set.hpp): all of them, or none.

#include <string>

#include "fit.hpp"

namespace mars::identify {

/// Coefficient file text: io::coefficientsJson plus "std_error" and "fit" members.
std::string coefficientJson(const FitResult& r, const std::string& source, const VehicleModel& veh);

/// Markdown report: parameters with standard errors, held-out RMS and R^2, warnings, solver.
std::string fitReport(const FitResult& r, const Samples& s, const std::string& source, const VehicleModel& veh,
                      const FitOptions& opt);

/// The series as CSV (t, test flag, thrust and torques measured, fitted, compensated).
std::string seriesCsv(const FitResult& r);

}  // namespace mars::identify
