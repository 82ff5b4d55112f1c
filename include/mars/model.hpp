#pragma once
/// @file
/// Umbrella header of mars/model: rotor aerodynamics, airframes, net wrench, rigid-body dynamics.
#include "mars/model/airframe.hpp"
#include "mars/model/dynamics.hpp"
#include "mars/model/near_hover_map.hpp"
#include "mars/model/rotor.hpp"
#include "mars/model/wrench.hpp"
