// Exact ray intersection of undisplaced shapes (RenderMan quadrics and the
// bilinear patch), in object space: objects with no displacement skip all
// range machinery.
#pragma once

#include <optional>

#include "worker/intersect.h"
#include "worker/shape.h"

namespace relief::render {

/// The nearest hit in (ray.tmin, ray.tmax), with (u, v) in RenderMan
/// parameterization; nullopt for a miss.
std::optional<Hit> intersect_analytic(const geo::ShapeParams& shape, const Ray& ray);

}  // namespace relief::render
