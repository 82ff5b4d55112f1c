#pragma once
/// @file
/// Umbrella header of mars/recovery: the multi-stage recovery policy.
#include "mars/recovery/policy.hpp"
