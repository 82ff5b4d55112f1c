#pragma once
/// @file
/// Umbrella header of the model checkers (mars/testing/): Jacobians against finite differences
/// and declared block patterns against the computed F. Not included by mars/mars.hpp.

#include "mars/testing/jacobians.hpp"
