#pragma once
/// @file
/// Umbrella header of mars/sim (target mars::sim): plant, sensors, attacks, controller,
/// missions, flight computers, closed-loop trials and the CSV log. Not part of mars.hpp.
#include "mars/sim/attacks.hpp"
#include "mars/sim/baselines.hpp"
#include "mars/sim/computer.hpp"
#include "mars/sim/controller.hpp"
#include "mars/sim/dae.hpp"
#include "mars/sim/log.hpp"
#include "mars/sim/mars_computer.hpp"
#include "mars/sim/mission.hpp"
#include "mars/sim/mixer.hpp"
#include "mars/sim/plant.hpp"
#include "mars/sim/random.hpp"
#include "mars/sim/sensors.hpp"
#include "mars/sim/trial.hpp"
#include "mars/sim/wind.hpp"
