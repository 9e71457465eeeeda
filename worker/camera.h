// The pinhole camera of a scene, resolved once: its frame (forward, right,
// up), the angular size of one pixel, and the stratified samples of a pixel.
// Every camera ray of a render comes from Camera::primary, so the raster
// convention (pixel centres, fov across the shorter side, `up` to raster -y)
// lives in one place.
#pragma once

#include <cmath>

#include "proto/scene.h"
#include "shaders/range/vec3.h"

namespace relief::render {

/// A ray in world space with its footprint: the width of one pixel at
/// parameter t is footprint0 + footprint1 * t.
struct WorldRay {
  Vec3<double> origin, dir;  ///< dir need not be unit
  double footprint0 = 0, footprint1 = 0;
};

class Camera {
 public:
  /// `spp` samples per pixel (the scene's, or an override).
  Camera(const scene::Camera& cam, int spp);

  int spp() const { return spp_; }
  const Vec3<double>& eye() const { return eye_; }

  /// The ray through sample `sample` (0 .. spp-1) of pixel (x, y): the
  /// centre of cell `sample` of an m x m grid over the pixel (m = ceil
  /// sqrt spp; spp 1: the pixel centre), with a footprint of one pixel's
  /// angular size times the distance.
  WorldRay primary(int x, int y, int sample) const;

  /// The depth of the point at t along dir, measured along the view axis.
  double depth(double t, const Vec3<double>& dir) const { return t * dot(dir, forward_); }
  /// The width of one pixel at a hit t along dir (a primary ray's footprint).
  double footprint_at(double t, const Vec3<double>& dir) const {
    return pixel_angle_ * t * std::sqrt(dot(dir, dir));
  }
  /// A secondary ray's constant footprint, from the primary hit's t.
  double secondary_footprint(double t) const { return pixel_angle_ * t; }

 private:
  Vec3<double> eye_, forward_, right_, up_;
  int width_, height_, spp_;
  int grid_;            ///< m: the samples' grid is m x m
  double pixel_angle_;  ///< one pixel, per unit distance
};

}  // namespace relief::render
