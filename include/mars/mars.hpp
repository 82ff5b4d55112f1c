#pragma once
/// @file
/// Umbrella header of the mars core (everything except sim/ and io/).
#include "mars/concepts.hpp"
#include "mars/core.hpp"
#include "mars/detection.hpp"
#include "mars/estimation.hpp"
#include "mars/model.hpp"
#include "mars/pipeline.hpp"
#include "mars/recovery.hpp"
