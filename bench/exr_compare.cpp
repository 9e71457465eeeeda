// Error of one render against a reference, for the benchmarks: depth error
// in pixel footprints (mean, 99th percentile, max) over pixels both hit, the
// normal error in degrees, colour RMSE and PSNR over R G B, the fraction of
// pixels whose hit/miss differs, and a count of non-finite R G B A values.
// The depth maximum is also given over interior pixels: those whose 3 x 3
// neighbourhood is hit in both images, with the reference's 1/Z smooth there
// (second differences within 2% of it). At a silhouette a ray that passes within
// the tolerance of an edge may hit it in one image and the surface far behind
// in the other: its depth error says nothing of the method's accuracy.
//   build/bin/exr_compare TEST.exr REF.exr FOOTPRINT_PER_UNIT_DEPTH [--json]
//       [--camera EX,EY,EZ,LX,LY,LZ,UX,UY,UZ,FOV_DEG[,SPP]]
// Without --json it prints one CSV row: depth mean, depth max, hit/miss.
//
// With --camera (the scene's camera) and an `err` channel in both images,
// --json adds the check of the certified error (docs/render.md): on every
// interior pixel, the two hits' distance along the normal, |dZ| / (fp Z_ref)
// x |cos(ray, N_ref)| in footprints at the reference's hit, must not exceed
// err (scaled to the reference's footprint, Z_test / Z_ref) plus the
// reference's err. Z is stored as float: the rounding of both Z values is
// taken off |dZ| first, so the check resolves differences down to that
// rounding (about 1e-7 of Z). A pixel whose err is NaN (no bound: a
// tessellated triangle) is counted as unbounded and not checked.
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

struct Img {
  int w = 0, h = 0, nc = 0;
  int r = -1, g = -1, b = -1, a = -1, z = -1, nx = -1, ny = -1, nz = -1, err = -1;
  std::vector<float> px;
  float at(std::size_t i, int c) const { return px[i * nc + c]; }
};

bool read(const char* path, Img& m) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) return false;
  const OIIO::ImageSpec& s = in->spec();
  m.w = s.width;
  m.h = s.height;
  m.nc = s.nchannels;
  m.r = s.channelindex("R");
  m.g = s.channelindex("G");
  m.b = s.channelindex("B");
  m.a = s.channelindex("A");
  m.z = s.channelindex("Z");
  m.nx = s.channelindex("N.X");
  m.ny = s.channelindex("N.Y");
  m.nz = s.channelindex("N.Z");
  m.err = s.channelindex("err");
  if (m.z < 0 || m.a < 0 || m.r < 0 || m.g < 0 || m.b < 0) return false;
  m.px.resize(static_cast<std::size_t>(m.w) * m.h * m.nc);
  return in->read_image(0, 0, 0, m.nc, OIIO::TypeDesc::FLOAT, m.px.data());
}

/// The scene's camera, as worker/camera.cpp makes its primary rays: only
/// the direction of a pixel's first sample matters here.
struct CameraFrame {
  double forward[3], right[3], up[3];
  double pixel_angle = 0;
  int grid = 1;
  int width = 0, height = 0;
};

void unit(double v[3]) {
  double l = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (l > 0)
    for (int k = 0; k < 3; ++k) v[k] /= l;
}

void cross3(const double a[3], const double b[3], double c[3]) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

/// "EX,EY,EZ,LX,LY,LZ,UX,UY,UZ,FOV[,SPP]" for an image of w x h.
bool parse_camera(const char* text, int w, int h, CameraFrame& cam) {
  double v[11] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1};
  int n = 0;
  for (const char* p = text; n < 11 && *p;) {
    char* end = nullptr;
    v[n++] = std::strtod(p, &end);
    if (end == p) return false;
    p = *end == ',' ? end + 1 : end;
  }
  if (n < 10) return false;
  for (int k = 0; k < 3; ++k) cam.forward[k] = v[3 + k] - v[k];
  unit(cam.forward);
  cross3(cam.forward, v + 6, cam.right);
  unit(cam.right);
  cross3(cam.right, cam.forward, cam.up);
  cam.pixel_angle = 2.0 * std::tan(v[9] * M_PI / 360.0) / std::min(w, h);
  cam.grid = static_cast<int>(std::ceil(std::sqrt(v[10])));
  cam.width = w;
  cam.height = h;
  return true;
}

/// The unit direction of pixel (x, y)'s first camera sample.
void ray_dir(const CameraFrame& cam, int x, int y, double d[3]) {
  double s = 0.5 / cam.grid;
  double ndc_x = (x + s - cam.width * 0.5) * cam.pixel_angle;
  double ndc_y = -(y + s - cam.height * 0.5) * cam.pixel_angle;
  for (int k = 0; k < 3; ++k) d[k] = cam.forward[k] + cam.right[k] * ndc_x + cam.up[k] * ndc_y;
  unit(d);
}

/// Half a float ulp of |z|: how far the stored Z may be from the depth.
double half_ulp(float z) {
  float a = std::fabs(z);
  return 0.5 * (double(std::nextafter(a, INFINITY)) - double(a));
}

}  // namespace

int main(int argc, char** argv) {
  bool json = false;
  const char* camera = nullptr;
  bool usage = argc < 4;
  for (int i = 4; i < argc && !usage; ++i) {
    if (std::strcmp(argv[i], "--json") == 0)
      json = true;
    else if (std::strcmp(argv[i], "--camera") == 0 && i + 1 < argc)
      camera = argv[++i];
    else
      usage = true;
  }
  if (usage) {
    std::fprintf(stderr,
                 "usage: exr_compare TEST.exr REF.exr FOOTPRINT_PER_UNIT_DEPTH [--json] "
                 "[--camera EX,EY,EZ,LX,LY,LZ,UX,UY,UZ,FOV_DEG[,SPP]]\n");
    return 2;
  }
  Img t, ref;
  if (!read(argv[1], t) || !read(argv[2], ref) || t.w != ref.w || t.h != ref.h) {
    std::fprintf(stderr, "exr_compare: cannot read, or the sizes differ\n");
    return 2;
  }
  double fp = std::atof(argv[3]);
  CameraFrame cam;
  if (camera && !parse_camera(camera, t.w, t.h, cam)) {
    std::fprintf(stderr, "exr_compare: --camera wants 10 or 11 numbers\n");
    return 2;
  }
  const bool check_err = camera && t.err >= 0 && ref.err >= 0 && ref.nx >= 0;
  // The err check's counters: pixels checked, violations, pixels without a
  // bound, the largest ratio of the distance to its bound (and where).
  long err_checked = 0, err_violations = 0, err_unbounded = 0;
  double err_max_ratio = 0;
  long err_worst = -1;
  std::vector<double> depth;
  double sum = 0, mx = 0, mx_interior = 0, nsum = 0, nmax = 0, se = 0;
  std::size_t interior = 0;
  auto hit = [](const Img& m, int x, int y) {
    return m.at(static_cast<std::size_t>(y) * m.w + x, m.a) > 0;
  };
  auto inv_z = [&](int x, int y) {
    return 1.0 / ref.at(static_cast<std::size_t>(y) * ref.w + x, ref.z);
  };
  auto is_interior = [&](int x, int y) {
    if (x < 1 || y < 1 || x + 1 >= ref.w || y + 1 >= ref.h) return false;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if (!hit(t, x + dx, y + dy) || !hit(ref, x + dx, y + dy)) return false;
    // 1/Z is affine in the image over a plane: its second differences through
    // the pixel stay small on a smooth surface and jump at an occluding edge.
    double c = inv_z(x, y);
    for (auto [dx, dy] : {std::pair{1, 0}, {0, 1}, {1, 1}, {1, -1}}) {
      double d2 = inv_z(x - dx, y - dy) + inv_z(x + dx, y + dy) - 2 * c;
      if (!(std::fabs(d2) <= 0.02 * c)) return false;
    }
    return true;
  };
  long differ = 0, nonfinite = 0, normals = 0;
  std::size_t n = static_cast<std::size_t>(t.w) * t.h;
  for (std::size_t i = 0; i < n; ++i) {
    for (int c : {t.r, t.g, t.b, t.a}) nonfinite += !std::isfinite(t.at(i, c));
    for (int k = 0; k < 3; ++k) {
      double d = double(t.at(i, k == 0   ? t.r
                                : k == 1 ? t.g
                                         : t.b)) -
                 double(ref.at(i, k == 0   ? ref.r
                                  : k == 1 ? ref.g
                                           : ref.b));
      se += std::isfinite(d) ? d * d : 1.0;
    }
    bool h1 = t.at(i, t.a) > 0, h2 = ref.at(i, ref.a) > 0;
    if (h1 != h2) {
      ++differ;
      continue;
    }
    if (!h1) continue;
    double e = std::fabs(double(t.at(i, t.z)) - double(ref.at(i, ref.z))) /
               (fp * double(ref.at(i, ref.z)));
    if (!std::isfinite(e)) e = 1e30;
    depth.push_back(e);
    sum += e;
    mx = std::max(mx, e);
    if (is_interior(static_cast<int>(i % t.w), static_cast<int>(i / t.w))) {
      ++interior;
      mx_interior = std::max(mx_interior, e);
      if (check_err) {
        double et = t.at(i, t.err), er = ref.at(i, ref.err);
        if (std::isnan(et) || std::isnan(er)) {
          ++err_unbounded;
        } else {
          double d[3];
          ray_dir(cam, static_cast<int>(i % t.w), static_cast<int>(i / t.w), d);
          double n3[3] = {ref.at(i, ref.nx), ref.at(i, ref.ny), ref.at(i, ref.nz)};
          unit(n3);
          double cosine = std::fabs(d[0] * n3[0] + d[1] * n3[1] + d[2] * n3[2]);
          float zt = t.at(i, t.z), zr = ref.at(i, ref.z);
          double dz =
              std::max(0.0, std::fabs(double(zt) - double(zr)) - half_ulp(zt) - half_ulp(zr));
          double distance = dz / (fp * double(zr)) * cosine;
          double bound = et * (double(zt) / double(zr)) + er;
          double ratio = bound > 0 ? distance / bound : (distance > 0 ? INFINITY : 0.0);
          ++err_checked;
          err_violations += distance > bound;
          if (ratio > err_max_ratio || err_worst < 0) {
            err_max_ratio = std::max(err_max_ratio, ratio);
            err_worst = static_cast<long>(i);
          }
        }
      }
    }
    if (t.nx >= 0 && ref.nx >= 0) {
      double a[3] = {t.at(i, t.nx), t.at(i, t.ny), t.at(i, t.nz)};
      double b[3] = {ref.at(i, ref.nx), ref.at(i, ref.ny), ref.at(i, ref.nz)};
      double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]};
      double d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
      // atan2 of |a x b| and a . b: accurate for small angles, where acos is not.
      double deg = std::atan2(std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]), d) * 180.0 / M_PI;
      if (!std::isfinite(deg)) deg = 180;
      nsum += deg;
      nmax = std::max(nmax, deg);
      ++normals;
    }
  }
  double mean = depth.empty() ? 0.0 : sum / depth.size();
  double p99 = 0;
  if (!depth.empty()) {
    std::size_t k = std::min(depth.size() - 1, static_cast<std::size_t>(0.99 * depth.size()));
    std::nth_element(depth.begin(), depth.begin() + k, depth.end());
    p99 = depth[k];
  }
  // Colour: OpenImageIO's compare over R G B (the first three channels of
  // relief's EXR), as idiff reports it.
  double rmse = std::sqrt(se / (3.0 * n)), psnr = rmse > 0 ? 20.0 * std::log10(1.0 / rmse) : 999.0;
  if (t.r == 0 && t.g == 1 && t.b == 2 && ref.r == 0 && ref.g == 1 && ref.b == 2) {
    OIIO::ImageBuf ta(argv[1]), ra(argv[2]);
    OIIO::ROI roi(0, t.w, 0, t.h, 0, 1, 0, 3);
    auto cr = OIIO::ImageBufAlgo::compare(ta, ra, 0.0f, 0.0f, roi);
    if (!ta.has_error() && !ra.has_error()) {
      rmse = cr.rms_error;
      psnr = cr.PSNR;
    }
  }
  double hm = double(differ) / n;
  if (!std::isfinite(psnr)) psnr = 999.0;  // identical colours
  if (!json) {
    std::printf("%.4f,%.4f,%.5f\n", mean, mx, hm);
    return 0;
  }
  std::printf(
      "{\"depth_mean_px\":%.6g,\"depth_p99_px\":%.6g,\"depth_max_px\":%.6g,"
      "\"normal_mean_deg\":%.6g,\"normal_max_deg\":%.6g,\"rmse\":%.6g,\"psnr_db\":%.4g,"
      "\"hit_miss_differ\":%.6g,\"nonfinite_rgba\":%ld,\"pixels_both_hit\":%zu,"
      "\"depth_max_interior_px\":%.6g,\"pixels_interior\":%zu",
      mean, p99, mx, normals ? nsum / normals : 0.0, nmax, rmse, psnr, hm, nonfinite, depth.size(),
      mx_interior, interior);
  if (check_err) {
    std::printf(
        ",\"err_checked\":%ld,\"err_violations\":%ld,\"err_unbounded\":%ld,"
        "\"err_max_ratio\":%.6g,\"err_worst_x\":%ld,\"err_worst_y\":%ld",
        err_checked, err_violations, err_unbounded,
        std::isfinite(err_max_ratio) ? err_max_ratio : 1e308, err_worst < 0 ? -1 : err_worst % t.w,
        err_worst < 0 ? -1 : err_worst / t.w);
  }
  std::printf("}\n");
  return 0;
}
