#pragma once
/// @file
/// Umbrella header of mars/detection: residuals, CUSUM, chi-square, sliding window.
#include "mars/detection/chi_square.hpp"
#include "mars/detection/cusum.hpp"
#include "mars/detection/input.hpp"
#include "mars/detection/residual.hpp"
#include "mars/detection/window.hpp"
