#pragma once
/// @file
/// Umbrella header of mars/estimation: generic manifold EKF, states, measurement models,
/// the resilient (no-IMU) estimator, the IMU-driven standard estimator, the adapter that lets
/// an autopilot's own estimator stand in for it, and the tachometer monitor.
#include "mars/estimation/aided_filter.hpp"
#include "mars/estimation/ekf.hpp"
#include "mars/estimation/external.hpp"
#include "mars/estimation/heading_vote.hpp"
#include "mars/estimation/measurements.hpp"
#include "mars/estimation/resilient.hpp"
#include "mars/estimation/standard.hpp"
#include "mars/estimation/state.hpp"
#include "mars/estimation/tachometer_monitor.hpp"
