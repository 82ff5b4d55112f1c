#pragma once
/// @file Umbrella header of mars/estimation: generic manifold EKF, states, measurement models,
/// the resilient (no-IMU) estimator and the IMU-driven standard estimator.
#include "mars/estimation/aided_filter.hpp"
#include "mars/estimation/ekf.hpp"
#include "mars/estimation/measurements.hpp"
#include "mars/estimation/resilient.hpp"
#include "mars/estimation/standard.hpp"
#include "mars/estimation/state.hpp"
