// Umbrella header for relief's range arithmetic: the five domains, 3-vectors
// and noise, behind one operator and built-in surface.
#pragma once

#include "shaders/range/domain.h"
#include "shaders/range/noise.h"
#include "shaders/range/vec3.h"
