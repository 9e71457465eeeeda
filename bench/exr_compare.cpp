// Depth error of one render against a reference, for the render benchmark:
// mean and max |Z - Z_ref| in pixel footprints over pixels both hit, and the
// fraction of pixels whose hit/miss differs. Prints one CSV row.
//   build/bin/exr_compare TEST.exr REF.exr FOOTPRINT_PER_UNIT_DEPTH
#include <OpenImageIO/imageio.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace {
bool read_z(const char* path, int& w, int& h, std::vector<float>& z, std::vector<float>& a) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) return false;
  const OIIO::ImageSpec& s = in->spec();
  w = s.width;
  h = s.height;
  int zc = s.channelindex("Z"), ac = s.channelindex("A");
  if (zc < 0 || ac < 0) return false;
  std::vector<float> all(static_cast<std::size_t>(w) * h * s.nchannels);
  if (!in->read_image(0, 0, 0, s.nchannels, OIIO::TypeDesc::FLOAT, all.data())) return false;
  z.resize(static_cast<std::size_t>(w) * h);
  a.resize(z.size());
  for (std::size_t i = 0; i < z.size(); ++i) {
    z[i] = all[i * s.nchannels + zc];
    a[i] = all[i * s.nchannels + ac];
  }
  return true;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: exr_compare TEST.exr REF.exr FOOTPRINT_PER_UNIT_DEPTH\n");
    return 2;
  }
  int w1, h1, w2, h2;
  std::vector<float> z1, a1, z2, a2;
  if (!read_z(argv[1], w1, h1, z1, a1) || !read_z(argv[2], w2, h2, z2, a2) || w1 != w2 ||
      h1 != h2) {
    std::fprintf(stderr, "exr_compare: cannot read or sizes differ\n");
    return 2;
  }
  double fp = std::atof(argv[3]);
  double sum = 0, mx = 0;
  long both = 0, differ = 0;
  for (std::size_t i = 0; i < z1.size(); ++i) {
    bool h_1 = a1[i] > 0, h_2 = a2[i] > 0;
    if (h_1 != h_2) {
      ++differ;
      continue;
    }
    if (!h_1) continue;
    double e = std::fabs(double(z1[i]) - double(z2[i])) / (fp * double(z2[i]));
    sum += e;
    mx = std::max(mx, e);
    ++both;
  }
  std::printf("%.4f,%.4f,%.5f\n", both ? sum / both : 0.0, mx, double(differ) / z1.size());
  return 0;
}
