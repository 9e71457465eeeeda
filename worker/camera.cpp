// The camera's frame and its primary rays (camera.h). The arithmetic, order
// of operations included, is the renderer's since the first image: images
// are compared bit for bit.
#include "worker/camera.h"

#include <algorithm>

#include "worker/vector_math.h"

namespace relief::render {

Camera::Camera(const scene::Camera& cam, int spp)
    : eye_(cam.eye), width_(cam.width), height_(cam.height), spp_(spp) {
  forward_ = unit_or_zero(cam.look_at - eye_);
  right_ = unit_or_zero(cross(forward_, cam.up));
  up_ = cross(right_, forward_);
  double half = std::tan(cam.fov_deg * M_PI / 360.0);
  pixel_angle_ = 2.0 * half / std::min(cam.width, cam.height);
  grid_ = static_cast<int>(std::ceil(std::sqrt(double(spp))));
}

WorldRay Camera::primary(int x, int y, int sample) const {
  const int m = grid_;
  double sx = (sample % m + 0.5) / m, sy = (sample / m + 0.5) / m;
  double ndc_x = (x + sx - width_ * 0.5) * pixel_angle_;
  double ndc_y = -(y + sy - height_ * 0.5) * pixel_angle_;
  WorldRay r;
  r.origin = eye_;
  r.dir = forward_ + (right_ * ndc_x + up_ * ndc_y);
  r.footprint0 = 0.0;
  r.footprint1 = pixel_angle_ * std::sqrt(dot(r.dir, r.dir));
  return r;
}

}  // namespace relief::render
