#pragma once
/// @file
/// Umbrella header of mars/core: status codes and math helpers.
#include "mars/core/cholesky.hpp"
#include "mars/core/compiler.hpp"
#include "mars/core/math.hpp"
#include "mars/core/status.hpp"
