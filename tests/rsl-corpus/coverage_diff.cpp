// coverage_diff DIRECT.exr REFERENCE.exr: compares the alpha (coverage) of two
// renders of one scene pixel by pixel and counts NaNs in the first. Prints one
// JSON line: {"pixels", "alpha_differs" (pixels whose A differs by more than
// 0.001), "max_alpha_diff", "nan_pixels", "coverage", "reference_coverage"}.
// Exit 0 when both images could be read, 2 otherwise.
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace {

struct Image {
  OIIO::ImageSpec spec;
  std::vector<float> px;
  int alpha = -1;
};

bool read(const char* path, Image& img) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) {
    std::fprintf(stderr, "coverage_diff: cannot read %s: %s\n", path, OIIO::geterror().c_str());
    return false;
  }
  img.spec = in->spec();
  img.px.resize(static_cast<std::size_t>(img.spec.width) * img.spec.height * img.spec.nchannels);
  if (!in->read_image(0, 0, 0, img.spec.nchannels, OIIO::TypeDesc::FLOAT, img.px.data())) {
    std::fprintf(stderr, "coverage_diff: %s: %s\n", path, in->geterror().c_str());
    return false;
  }
  for (int c = 0; c < img.spec.nchannels; ++c) {
    if (img.spec.channel_name(c) == "A") img.alpha = c;
  }
  if (img.alpha < 0) std::fprintf(stderr, "coverage_diff: %s has no A channel\n", path);
  return img.alpha >= 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: coverage_diff DIRECT.exr REFERENCE.exr\n");
    return 2;
  }
  Image a, b;
  if (!read(argv[1], a) || !read(argv[2], b)) return 2;
  if (a.spec.width != b.spec.width || a.spec.height != b.spec.height) {
    std::fprintf(stderr, "coverage_diff: the images differ in size\n");
    return 2;
  }
  const std::size_t n = static_cast<std::size_t>(a.spec.width) * a.spec.height;
  std::size_t differs = 0, nan = 0;
  double max_diff = 0, cov = 0, ref = 0;
  for (std::size_t i = 0; i < n; ++i) {
    bool bad = false;
    for (int c = 0; c < a.spec.nchannels; ++c) {
      float v = a.px[i * a.spec.nchannels + c];
      if (std::isnan(v)) bad = true;
    }
    nan += bad;
    double x = a.px[i * a.spec.nchannels + a.alpha], y = b.px[i * b.spec.nchannels + b.alpha];
    double d = std::fabs(x - y);
    max_diff = std::max(max_diff, d);
    differs += d > 0.001;
    cov += x;
    ref += y;
  }
  std::printf(
      "{\"pixels\": %zu, \"alpha_differs\": %zu, \"max_alpha_diff\": %.6g, \"nan_pixels\": %zu, "
      "\"coverage\": %.6g, \"reference_coverage\": %.6g}\n",
      n, differs, max_diff, nan, cov / n, ref / n);
  return 0;
}
