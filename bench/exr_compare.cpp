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
// Without --json it prints one CSV row: depth mean, depth max, hit/miss.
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
  int r = -1, g = -1, b = -1, a = -1, z = -1, nx = -1, ny = -1, nz = -1;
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
  if (m.z < 0 || m.a < 0 || m.r < 0 || m.g < 0 || m.b < 0) return false;
  m.px.resize(static_cast<std::size_t>(m.w) * m.h * m.nc);
  return in->read_image(0, 0, 0, m.nc, OIIO::TypeDesc::FLOAT, m.px.data());
}

}  // namespace

int main(int argc, char** argv) {
  bool json = argc == 5 && std::strcmp(argv[4], "--json") == 0;
  if (argc != 4 && !json) {
    std::fprintf(stderr, "usage: exr_compare TEST.exr REF.exr FOOTPRINT_PER_UNIT_DEPTH [--json]\n");
    return 2;
  }
  Img t, ref;
  if (!read(argv[1], t) || !read(argv[2], ref) || t.w != ref.w || t.h != ref.h) {
    std::fprintf(stderr, "exr_compare: cannot read, or the sizes differ\n");
    return 2;
  }
  double fp = std::atof(argv[3]);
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
      "\"depth_max_interior_px\":%.6g,\"pixels_interior\":%zu}\n",
      mean, p99, mx, normals ? nsum / normals : 0.0, nmax, rmse, psnr, hm, nonfinite, depth.size(),
      mx_interior, interior);
  return 0;
}
