#pragma once
/// @file
/// Umbrella header of the file I/O component (JSON coefficient files). Not part of
/// mars.hpp: the core stays free of JSON.
#include "mars/io/coefficients.hpp"
#include "mars/io/json.hpp"
