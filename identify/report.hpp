#pragma once
/// @file Outputs of mars-identify: the coefficient file (JSON, with standard errors and
/// provenance), a Markdown fit report, the fitted-against-measured series (CSV) and its plot.
/// Every file is written atomically (temporary file, then rename): no partial output.

#include <string>

#include "fit.hpp"

namespace mars::identify {

/// Writes text to path through a temporary file in the same directory and a rename.
Error writeAtomically(const std::string& path, const std::string& text);

/// Coefficient file text: io::coefficientsJson plus "std_error" and "fit" members.
std::string coefficientJson(const FitResult& r, const std::string& source, const VehicleModel& veh);

/// Markdown report: parameters with standard errors, held-out RMS and R^2, warnings, solver.
std::string fitReport(const FitResult& r, const Samples& s, const std::string& source, const VehicleModel& veh,
                      const FitOptions& opt);

/// The series as CSV (t, test flag, thrust and torques measured, fitted, compensated).
std::string seriesCsv(const FitResult& r);

}  // namespace mars::identify
